"""Run bodies."""

from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict

from backend.runs.models import RunStatus
from sim_worker.specs.common import Outcome
from sim_worker.specs.results import EndReason, EventKind, Metrics

# A run's stored metrics: null until it is assessed (runs stored before this read {} for that).
StoredMetrics = Annotated[Metrics | None, BeforeValidator(lambda v: v or None)]


class EventOut(BaseModel):
    """A run event."""

    model_config = ConfigDict(from_attributes=True)
    t_s: float
    kind: EventKind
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
    status: RunStatus
    attempt: int
    worker_name: str | None
    queued_at: datetime | None
    started_at: datetime | None
    finished_at: datetime | None
    wall_time_s: float | None
    end_reason: EndReason | None
    error: str | None
    n_samples: int
    outcome: Outcome | None
    metrics: StoredMetrics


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


class ReportEvent(BaseModel):
    """An event as a run report lists it."""

    t_s: float
    kind: EventKind
    name: str
    reason: str


class ChannelStats(BaseModel):
    """A stored channel: its length and range."""

    channel: str
    n: int
    min: float | None
    max: float | None


class BaselineFigures(BaseModel):
    """The baseline a run was judged against."""

    run_id: int
    outcome: Outcome | None
    metrics: StoredMetrics


class RunReport(BaseModel):
    """A run's damage report: identity, fault, outcome, metrics, the baseline's figures, events, channels."""

    run_id: int
    campaign_id: int
    key: str
    fault: dict[str, Any] | None
    phase: str | None
    seed: int
    repetition: int
    outcome: Outcome | None
    metrics: StoredMetrics
    status: RunStatus
    error: str | None
    end_reason: EndReason | None
    wall_time_s: float | None
    baseline: BaselineFigures | None
    events: list[ReportEvent]
    channels: list[ChannelStats]
