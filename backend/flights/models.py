"""Imported flight logs: the flight's metadata and its series (same layout and codec as a run's)."""

from datetime import datetime
from typing import Any

from sqlalchemy import Float, ForeignKey, Integer, LargeBinary, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from backend.core.db import Base, utcnow
from backend.core.types import JSONType, UTCDateTime


class Flight(Base):
    """A real flight log taken in: the core's `FlightMeta` (typed columns for lists and search, the whole of
    it in `meta`), its events, who uploaded it and when."""

    __tablename__ = "flights"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), index=True)
    source_format: Mapped[str] = mapped_column(String(20), index=True)  # ulog | dataflash | tlog | csv | parquet
    sha256: Mapped[str] = mapped_column(String(64), index=True)  # of the uploaded file
    size_bytes: Mapped[int] = mapped_column(Integer)
    duration_s: Mapped[float] = mapped_column(Float)
    start_time_utc: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    n_samples: Mapped[int] = mapped_column(Integer)
    rate_hz: Mapped[float] = mapped_column(Float)
    channels: Mapped[list[str]] = mapped_column(JSONType, default=list)
    # `FlightMeta` as JSON: raw message names, vehicle, warnings, everything the typed columns do not hold
    meta: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)
    events: Mapped[list[dict[str, Any]]] = mapped_column(JSONType, default=list)
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"), nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow, index=True)


class FlightSeries(Base):
    """One channel of one flight: the whole column as a byte-shuffled, zstd-compressed blob plus stats
    (the columns of `run_series`, keyed by the flight; `backend.timeseries` reads and writes both)."""

    __tablename__ = "flight_series"
    __table_args__ = (UniqueConstraint("flight_id", "channel", name="uq_flight_series_flight_channel"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    flight_id: Mapped[int] = mapped_column(ForeignKey("flights.id", ondelete="CASCADE"), index=True)
    channel: Mapped[str] = mapped_column(String(100))
    dtype: Mapped[str] = mapped_column(String(8))
    codec: Mapped[str] = mapped_column(String(20), default="shuffle-zstd")
    n: Mapped[int] = mapped_column(Integer)
    vmin: Mapped[float | None] = mapped_column(Float, nullable=True)
    vmax: Mapped[float | None] = mapped_column(Float, nullable=True)
    data: Mapped[bytes] = mapped_column(LargeBinary)
