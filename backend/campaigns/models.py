"""Campaigns: a spec expanded into runs, with a status derived from them."""

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import ForeignKey, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from backend.core.db import Base, utcnow
from backend.core.types import JSONType, UTCDateTime


class CampaignStatus(StrEnum):
    """Life cycle of a campaign."""

    draft = "draft"
    queued = "queued"
    running = "running"
    completed = "completed"
    failed = "failed"
    cancelled = "cancelled"


class FinalCampaignStatus(StrEnum):
    """The statuses a campaign ends in (published in the API, so the UI's copy comes from here)."""

    completed = "completed"
    failed = "failed"
    cancelled = "cancelled"


FINAL_CAMPAIGN: frozenset[CampaignStatus] = frozenset(CampaignStatus(s.value) for s in FinalCampaignStatus)


class Campaign(Base):
    """A fault campaign as submitted (spec kept verbatim) and its state."""

    __tablename__ = "campaigns"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), index=True)
    description: Mapped[str] = mapped_column(Text, default="")
    spec: Mapped[dict[str, Any]] = mapped_column(JSONType)
    queue: Mapped[str] = mapped_column(String(100), default="sitl")
    status: Mapped[str] = mapped_column(String(20), default=CampaignStatus.draft.value, index=True)
    n_runs: Mapped[int] = mapped_column(Integer, default=0)
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"), nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow, index=True)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    cancel_reason: Mapped[str | None] = mapped_column(Text, nullable=True)
    cloned_from_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
