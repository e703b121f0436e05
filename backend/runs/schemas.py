"""Run bodies."""

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict


class EventOut(BaseModel):
    """A run event."""

    model_config = ConfigDict(from_attributes=True)
    t_s: float
    kind: str
    name: str
    reason: str
    data: dict[str, Any]


class RunOut(BaseModel):
    """A run in lists."""

    model_config = ConfigDict(from_attributes=True)
    id: int
    campaign_id: int
    key: str
    is_baseline: bool
    baseline_run_id: int | None
    fault_id: str | None
    fault: dict[str, Any] | None
    phase: str | None
    repetition: int
    seed: int
    status: str
    attempt: int
    worker_name: str | None
    queued_at: datetime | None
    started_at: datetime | None
    finished_at: datetime | None
    wall_time_s: float | None
    end_reason: str | None
    error: str | None
    n_samples: int
    outcome: str | None
    metrics: dict[str, Any] | None


class RunDetail(RunOut):
    """A run with its spec and events."""

    spec: dict[str, Any]
    events: list[EventOut]
    channels: list[str]
    extra: dict[str, Any] | None = None
    tlog_bytes: int | None = None


class RunPage(BaseModel):
    """A page of runs."""

    items: list[RunOut]
    total: int
    offset: int
    limit: int


class SeriesOut(BaseModel):
    """One channel of a time-series response (its own time base when decimated)."""

    t_s: list[float]
    values: list[float | None]


class TimeseriesOut(BaseModel):
    """Selected channels of a run, full resolution or decimated."""

    run_id: int
    method: str
    max_points: int | None
    n_total: int
    t0: float | None
    t1: float | None
    channels: dict[str, SeriesOut]
