"""Flight bodies: list items (no large fields), the detail with the core's `FlightMeta`, the series document."""

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from backend.runs.schemas import SeriesOut
from sim_worker.flights.record import FlightMeta, SourceFormat
from sim_worker.specs.results import Event


class FlightOut(BaseModel):
    """A flight in lists: identity, format, size and extent; no channel list, raw names or events."""

    model_config = ConfigDict(from_attributes=True)
    id: int
    name: str
    source_format: SourceFormat
    sha256: str
    size_bytes: int = Field(description="bytes of the uploaded file")
    duration_s: float
    start_time_utc: datetime | None = Field(description="the log's wall clock at t_s = 0, where it has one")
    n_samples: int
    rate_hz: float
    n_channels: int
    n_warnings: int
    created_by: str | None = Field(description="who uploaded it (None once that user is gone)")
    created_at: datetime


class FlightDetail(FlightOut):
    """A flight with its whole metadata (raw message names, vehicle, warnings) and its events."""

    meta: FlightMeta
    events: list[Event]


class FlightPage(BaseModel):
    """A page of flights."""

    items: list[FlightOut]
    total: int
    offset: int
    limit: int


class FlightTimeseriesOut(BaseModel):
    """Selected channels of a flight, full resolution or decimated (a run's `TimeseriesOut`, keyed by flight)."""

    flight_id: int
    method: str
    max_points: int | None
    n_total: int
    t0: float | None
    t1: float | None
    channels: dict[str, SeriesOut]
