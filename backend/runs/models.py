"""Runs, their events and their time series (one compressed blob per channel)."""

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import (
    BigInteger,
    Boolean,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import Mapped, mapped_column

from backend.core.db import Base
from backend.core.types import JSONType, UTCDateTime


class RunStatus(StrEnum):
    """Life cycle of a run."""

    pending = "pending"  # created with its campaign, not queued yet
    queued = "queued"
    running = "running"
    completed = "completed"
    failed = "failed"
    cancelled = "cancelled"


class FinalRunStatus(StrEnum):
    """The statuses a run ends in (published in the API, so the UI's copy comes from here)."""

    completed = "completed"
    failed = "failed"
    cancelled = "cancelled"


FINAL_RUN: frozenset[RunStatus] = frozenset(RunStatus(s.value) for s in FinalRunStatus)

# Metrics copied into indexed/typed columns for campaign-wide queries; the whole set stays in `metrics`.
METRIC_COLUMNS = (
    "miss_distance_m",
    "impact",
    "flight_time_s",
    "altitude_lost_m",
    "distance_after_fault_m",
    "peak_roll_dev_rad",
    "peak_pitch_dev_rad",
    "peak_rate_radps",
    "detection_time_s",
    "mode_changes",
)


class Run(Base):
    """One flight of a campaign: spec in, outcome/metrics/series/events out."""

    __tablename__ = "runs"
    __table_args__ = (
        Index("ix_runs_campaign_fault_phase", "campaign_id", "fault_id", "phase"),
        # a campaign's progress counts and its document-cache state (campaigns/cache.py) from the index alone,
        # its pages in id order (docs/deploy.md "Scale")
        Index(
            "ix_runs_campaign_state",
            "campaign_id",
            "status",
            "outcome",
            "queued_at",
            "started_at",
            "finished_at",
            "attempt",
        ),
        Index("ix_runs_campaign_id", "campaign_id", "id"),
        UniqueConstraint("campaign_id", "key", name="uq_runs_campaign_key"),
    )
    id: Mapped[int] = mapped_column(primary_key=True)
    campaign_id: Mapped[int] = mapped_column(ForeignKey("campaigns.id", ondelete="CASCADE"))
    key: Mapped[str] = mapped_column(String(200))  # the planned run id from the campaign expansion
    baseline_run_id: Mapped[int | None] = mapped_column(
        ForeignKey("runs.id", ondelete="SET NULL"), nullable=True, index=True
    )
    is_baseline: Mapped[bool] = mapped_column(Boolean, default=False)
    fault_id: Mapped[str | None] = mapped_column(String(100), nullable=True, index=True)
    fault: Mapped[dict[str, Any] | None] = mapped_column(JSONType, nullable=True)
    phase: Mapped[str | None] = mapped_column(String(20), nullable=True, index=True)
    repetition: Mapped[int] = mapped_column(Integer, default=0)
    seed: Mapped[int] = mapped_column(BigInteger, default=0)
    spec: Mapped[dict[str, Any]] = mapped_column(JSONType)
    status: Mapped[str] = mapped_column(String(20), default=RunStatus.pending.value, index=True)
    attempt: Mapped[int] = mapped_column(Integer, default=0)
    task_id: Mapped[str | None] = mapped_column(String(100), nullable=True)
    worker_name: Mapped[str | None] = mapped_column(String(200), nullable=True)
    queued_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    # the lease of a running run: refreshed by the process flying it, so a dead one is told from a live one
    alive_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    wall_time_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    end_reason: Mapped[str | None] = mapped_column(String(50), nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    n_samples: Mapped[int] = mapped_column(Integer, default=0)
    outcome: Mapped[str | None] = mapped_column(String(20), nullable=True, index=True)
    metrics: Mapped[dict[str, Any] | None] = mapped_column(JSONType, nullable=True)
    miss_distance_m: Mapped[float | None] = mapped_column(Float, nullable=True)
    impact: Mapped[bool | None] = mapped_column(Boolean, nullable=True)
    flight_time_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    altitude_lost_m: Mapped[float | None] = mapped_column(Float, nullable=True)
    distance_after_fault_m: Mapped[float | None] = mapped_column(Float, nullable=True)
    peak_roll_dev_rad: Mapped[float | None] = mapped_column(Float, nullable=True)
    peak_pitch_dev_rad: Mapped[float | None] = mapped_column(Float, nullable=True)
    peak_rate_radps: Mapped[float | None] = mapped_column(Float, nullable=True)
    detection_time_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    mode_changes: Mapped[int | None] = mapped_column(Integer, nullable=True)
    # the damage analysis (`sim_worker.specs.results.RunAnalysis` as JSON): judgement, signature, error
    analysis: Mapped[dict[str, Any] | None] = mapped_column(JSONType, nullable=True)
    # what the engine reports beside the series, e.g. the paced-mode jitter figures and `overrun_flag`
    extra: Mapped[dict[str, Any] | None] = mapped_column(JSONType, nullable=True)
    # the next sequence number of the run's events, taken by `runs.service.next_event_seqs`
    event_seq: Mapped[int] = mapped_column(Integer, default=0, server_default="0")


class RunEvent(Base):
    """A timed event of a run (phase, fault onset/end, mode change, detection, end, retry, cancel).

    `seq` orders the events of one run that share a time; the database keeps it unique per run.
    """

    __tablename__ = "run_events"
    __table_args__ = (Index("uq_run_events_run_id_seq", "run_id", "seq", unique=True),)
    id: Mapped[int] = mapped_column(primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    seq: Mapped[int] = mapped_column(Integer)
    t_s: Mapped[float] = mapped_column(Float)
    kind: Mapped[str] = mapped_column(String(50))
    name: Mapped[str] = mapped_column(String(200))
    reason: Mapped[str] = mapped_column(Text, default="")
    data: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)


class RunSeries(Base):
    """One channel of one run: the whole column as a compressed blob (`codec`: docs/timeseries.md, storage
    plan) plus stats of the values as stored."""

    __tablename__ = "run_series"
    __table_args__ = (UniqueConstraint("run_id", "channel", name="uq_run_series_run_channel"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    channel: Mapped[str] = mapped_column(String(100))
    dtype: Mapped[str] = mapped_column(String(8))
    codec: Mapped[str] = mapped_column(String(20), default="shuffle-zstd")
    n: Mapped[int] = mapped_column(Integer)
    vmin: Mapped[float | None] = mapped_column(Float, nullable=True)
    vmax: Mapped[float | None] = mapped_column(Float, nullable=True)
    data: Mapped[bytes] = mapped_column(LargeBinary)


class RunTlog(Base):
    """The MAVLink traffic of a HIL run (simulator <-> flight computer) as a `.tlog`, zstd-compressed."""

    __tablename__ = "run_tlogs"
    id: Mapped[int] = mapped_column(primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), unique=True)
    size: Mapped[int] = mapped_column(Integer)  # bytes of the .tlog, uncompressed
    codec: Mapped[str] = mapped_column(String(20), default="zstd")
    data: Mapped[bytes] = mapped_column(LargeBinary)
