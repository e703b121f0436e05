"""Diagnosers as a resource: trained from the platform's campaigns, evaluated, one of them the default."""

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import Boolean, Float, ForeignKey, LargeBinary, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from backend.core.db import Base, utcnow
from backend.core.types import JSONType, UTCDateTime


class DiagnoserStatus(StrEnum):
    """Life cycle of a diagnoser: queued for training, training, ready to use, or failed."""

    pending = "pending"
    training = "training"
    ready = "ready"
    failed = "failed"


class EvaluationStatus(StrEnum):
    """Life cycle of a diagnoser's latest evaluation."""

    pending = "pending"
    running = "running"
    done = "done"
    failed = "failed"


class DiagnoserRow(Base):
    """A diagnoser trained on the platform: its skops file, what it was made from, its figures.

    `metrics` holds `training` (the core's account of the training) and `evaluations` (campaign id -> the
    core's evaluation dict). The evaluation under way is `eval_*`. At most one row is the default."""

    __tablename__ = "diagnosers"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), index=True)
    status: Mapped[str] = mapped_column(String(20), default=DiagnoserStatus.pending.value, index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    stage: Mapped[str] = mapped_column(Text, default="")  # what the training task is doing now
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    data: Mapped[bytes | None] = mapped_column(LargeBinary, nullable=True)  # the skops archive
    size_bytes: Mapped[int | None] = mapped_column(nullable=True)
    sha256: Mapped[str | None] = mapped_column(String(64), nullable=True, index=True)
    version: Mapped[str | None] = mapped_column(String(100), nullable=True)  # the file format
    features: Mapped[list[str]] = mapped_column(JSONType, default=list)
    campaign_ids: Mapped[list[int]] = mapped_column(JSONType, default=list)
    metrics: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)
    is_default: Mapped[bool] = mapped_column(Boolean, default=False, index=True)
    task_id: Mapped[str | None] = mapped_column(String(100), nullable=True)
    eval_status: Mapped[str | None] = mapped_column(String(20), nullable=True)
    eval_campaign_id: Mapped[int | None] = mapped_column(nullable=True)
    eval_progress: Mapped[float] = mapped_column(Float, default=0.0)
    eval_error: Mapped[str | None] = mapped_column(Text, nullable=True)
    eval_task_id: Mapped[str | None] = mapped_column(String(100), nullable=True)
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"), nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow, index=True)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
