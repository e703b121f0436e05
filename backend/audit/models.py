"""One row per audited action."""

from datetime import datetime
from typing import Any

from sqlalchemy import ForeignKey, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from backend.core.db import Base, utcnow
from backend.core.types import JSONType, UTCDateTime


class AuditEvent(Base):
    """An action of a user (or of the platform itself): kept when the user is deleted, with their name."""

    __tablename__ = "audit_events"
    id: Mapped[int] = mapped_column(primary_key=True)
    at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow, index=True)
    actor_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"), nullable=True)
    actor: Mapped[str] = mapped_column(String(100), default="")  # user name at the time ("" for the platform)
    actor_role: Mapped[str] = mapped_column(String(20), default="")
    action: Mapped[str] = mapped_column(String(50), index=True)  # e.g. campaign.start, user.update
    target_type: Mapped[str] = mapped_column(String(30), default="")  # campaign | user | api_token | ...
    target_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    client: Mapped[str] = mapped_column(String(100), default="")  # the client address
    detail: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)
