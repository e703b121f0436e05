"""Registered simulation workers (SITL, or HIL wired to a bench) and their heartbeat."""

from datetime import datetime
from enum import StrEnum

from sqlalchemy import ForeignKey, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from backend.core.db import Base, utcnow
from backend.core.types import UTCDateTime


class WorkerStatus(StrEnum):
    """What a registered worker is doing."""

    idle = "idle"
    busy = "busy"  # flying a run (`current_run_id`)
    offline = "offline"  # shut down, or silent for longer than `WORKER_STALE_AFTER_S`


class Worker(Base):
    """One worker process; `queue` is `sitl` or `hil.<bench>`."""

    __tablename__ = "workers"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    kind: Mapped[str] = mapped_column(String(10), default="sitl")
    bench: Mapped[str | None] = mapped_column(String(100), nullable=True)
    queue: Mapped[str] = mapped_column(String(100), default="sitl")
    hostname: Mapped[str] = mapped_column(String(200), default="")
    pid: Mapped[int] = mapped_column(Integer, default=0)
    concurrency: Mapped[int] = mapped_column(Integer, default=1)
    status: Mapped[str] = mapped_column(String(20), default=WorkerStatus.idle.value)
    current_run_id: Mapped[int | None] = mapped_column(ForeignKey("runs.id", ondelete="SET NULL"), nullable=True)
    started_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    last_heartbeat: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow, index=True)
    # HIL workers wired to a bench (`uavsim worker --bench`): the link and its state, refreshed by heartbeats
    protocol: Mapped[str | None] = mapped_column(String(30), nullable=True)
    endpoint: Mapped[str | None] = mapped_column(String(200), nullable=True)
    link_state: Mapped[str | None] = mapped_column(String(20), nullable=True)  # connected | listening | lost
    mavlink_out: Mapped[str | None] = mapped_column(String(300), nullable=True)
