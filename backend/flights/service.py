"""Flights: import a log with the core's importer, store it (row + series in the caller's transaction), list,
search, read, delete, compare with a run or another flight. Database work and the core's calls; no commit."""

import json
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import numpy as np
from sqlalchemy import delete, func, or_, select
from sqlalchemy.orm import Session

from backend.auth.models import User
from backend.core.errors import BadRequest, Conflict, NotFound
from backend.flights.models import Flight, FlightSeries
from backend.flights.schemas import FlightDetail, FlightOut
from backend.runs import service as runs_service
from backend.timeseries import service as ts
from sim_worker.flights.compare import DEFAULT_CHANNELS, Comparison, compare
from sim_worker.flights.record import Flight as FlightRecord
from sim_worker.flights.record import FlightImportError, FlightMeta, import_flight
from sim_worker.reports.validation import Side
from sim_worker.specs.results import Event, EventKind

# the suffix a log is saved under once its content said what it is (some readers look at the suffix)
SUFFIX = {"ulog": ".ulg", "dataflash": ".bin", "tlog": ".tlog", "csv": ".csv", "parquet": ".parquet"}


def read_log(*, path: Path, mapping_path: Path | None, name: str, max_samples: int) -> FlightRecord:
    """Import one log file with the core's importer; what it refuses is a 422 naming `file` with its message."""
    try:
        return import_flight(path, mapping_path=mapping_path, name=name, max_samples=max_samples)
    except FlightImportError as exc:
        raise BadRequest("file", str(exc)) from exc


def _start_time(meta: FlightMeta) -> datetime | None:
    if not meta.start_time_utc:
        return None
    try:
        return datetime.fromisoformat(meta.start_time_utc)
    except ValueError:
        return None


def store_flight(*, session: Session, record: FlightRecord, user: User | None) -> Flight:
    """Add a flight's row and its series (409 when the same file is stored already)."""
    meta = record.meta
    same = session.scalar(select(Flight.id).where(Flight.sha256 == meta.sha256).limit(1))
    if same is not None:
        raise Conflict(f"this file is already stored as flight {same}", field="file")
    row = Flight(
        name=meta.name,
        source_format=meta.source_format,
        sha256=meta.sha256,
        size_bytes=meta.size_bytes,
        duration_s=meta.duration_s,
        start_time_utc=_start_time(meta),
        n_samples=meta.n_samples,
        rate_hz=meta.rate_hz,
        channels=list(record.columns),
        meta=meta.model_dump(mode="json"),
        events=[e.model_dump(mode="json") for e in record.events],
        created_by_id=user.id if user is not None else None,
    )
    session.add(row)
    session.flush()
    ts.store_columns(session=session, flight_id=row.id, columns=record.columns)
    return row


def get_flight(*, session: Session, flight_id: int) -> Flight:
    """A flight, else 404 naming `flight_id`."""
    row = session.get(Flight, flight_id)
    if row is None:
        raise NotFound("flight", flight_id, field="flight_id")
    return row


def _like(q: str) -> str:
    """`q` as a LIKE pattern matching it anywhere, its own wildcards taken literally."""
    return "%" + q.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%"


def list_flights(
    *, session: Session, q: str | None = None, source_format: str | None = None, offset: int = 0, limit: int = 50
) -> tuple[list[Flight], int]:
    """Flights whose name (or file hash prefix) matches `q`, of one format, newest first; one page and the total."""
    stmt = select(Flight)
    if source_format is not None:
        stmt = stmt.where(Flight.source_format == source_format)
    if q:
        stmt = stmt.where(or_(Flight.name.ilike(_like(q), escape="\\"), Flight.sha256.startswith(q.lower())))
    total = session.scalar(select(func.count()).select_from(stmt.subquery())) or 0
    rows = session.scalars(stmt.order_by(Flight.id.desc()).offset(offset).limit(limit))
    return list(rows), int(total)


def delete_flight(*, session: Session, row: Flight) -> None:
    """Delete a flight and its series."""
    session.execute(delete(FlightSeries).where(FlightSeries.flight_id == row.id))
    session.delete(row)


def _usernames(*, session: Session, rows: list[Flight]) -> dict[int, str]:
    ids = {r.created_by_id for r in rows if r.created_by_id is not None}
    if not ids:
        return {}
    return {uid: name for uid, name in session.execute(select(User.id, User.username).where(User.id.in_(ids)))}


def _fields(row: Flight, names: dict[int, str]) -> dict[str, object]:
    return {
        "id": row.id,
        "name": row.name,
        "source_format": row.source_format,
        "sha256": row.sha256,
        "size_bytes": row.size_bytes,
        "duration_s": row.duration_s,
        "start_time_utc": row.start_time_utc,
        "n_samples": row.n_samples,
        "rate_hz": row.rate_hz,
        "n_channels": len(row.channels),
        "n_warnings": len(row.meta.get("warnings", [])),
        "created_by": names.get(row.created_by_id) if row.created_by_id is not None else None,
        "created_at": row.created_at,
    }


def flights_out(*, session: Session, rows: list[Flight]) -> list[FlightOut]:
    """List items of `rows` (one query for the uploaders' names)."""
    names = _usernames(session=session, rows=rows)
    return [FlightOut.model_validate(_fields(r, names)) for r in rows]


def flight_detail(*, session: Session, row: Flight) -> FlightDetail:
    """A flight with its metadata and events."""
    names = _usernames(session=session, rows=[row])
    return FlightDetail.model_validate(
        {
            **_fields(row, names),
            "meta": FlightMeta.model_validate(row.meta),
            "events": [Event.model_validate(e) for e in row.events],
        }
    )


# ------------------------------------------------------------------------------------------------ compare
# np.correlate over the full records is O(n_a * n_b): beyond this product an alignment by cross-correlation
# would hold a request thread for minutes (2e9 is two 30-minute records at 25 Hz, about a second here)
MAX_XCORR_PRODUCT = 2_000_000_000


@dataclass
class Compared:
    """A comparison and what it was computed from: both records' columns and how a report names them."""

    comparison: Comparison
    a_cols: dict[str, np.ndarray]
    b_cols: dict[str, np.ndarray]
    a: Side
    b: Side


def _record(
    *, session: Session, run_id: int | None, flight_id: int | None, channels: list[str]
) -> tuple[Side, dict[str, np.ndarray], list[Event]]:
    """How a report names it, columns (`channels` and `t_s`) and events of a run or a flight (404 naming the id)."""
    if run_id is not None:
        run = runs_service.get_run(session=session, run_id=run_id)
        cols = ts.load_columns(session=session, run_id=run.id, channels=channels)
        events = [
            Event(t_s=e.t_s, kind=EventKind(e.kind), name=e.name, reason=e.reason, data=e.data)
            for e in runs_service.events_of(session=session, run_id=run.id)
        ]
        if ts.TIME not in cols:
            raise Conflict(f"run {run.id} has no stored series (status {run.status})", field="run_id")
        items = [
            ("kind", "run"),
            ("campaign / key", f"campaign {run.campaign_id}, run {run.key}"),
            ("status", f"{run.status}, outcome {run.outcome or '-'}"),
            ("seed", str(run.seed)),
            ("spec", json.dumps(run.spec, sort_keys=True)),
        ]
        return Side(name=f"run {run.id}", items=items), cols, events
    assert flight_id is not None
    row = get_flight(session=session, flight_id=flight_id)
    cols = ts.load_columns(session=session, flight_id=row.id, channels=channels)
    items = [
        ("kind", "flight"),
        ("source", f"{row.source_format}, {row.size_bytes} bytes, sha256 {row.sha256}"),
        ("extent", f"{row.n_samples} samples at {row.rate_hz:g} Hz, {row.duration_s:.1f} s"),
        ("start", row.start_time_utc.isoformat() if row.start_time_utc is not None else "-"),
        ("uploaded", row.created_at.isoformat() if row.created_at is not None else "-"),
    ]
    side = Side(name=f"flight {row.id} ({row.name})", items=items)
    return side, cols, [Event.model_validate(e) for e in row.events]


def compare_records(
    *,
    session: Session,
    flight: Flight,
    run_id: int | None,
    flight_id: int | None,
    channels: list[str] | None,
    align_event: str | None,
    align_channel: str | None,
    max_lag_s: float,
) -> Compared:
    """The flight (A, the reference) against a run or another flight (B): per-channel RMSE, max error,
    correlation and Theil's U after the alignment asked for (the core's `compare`), with the columns it
    compared and the records' descriptions (for the report)."""
    if (run_id is None) == (flight_id is None):
        raise BadRequest("run_id", "give exactly one of run_id and flight_id to compare the flight with")
    if align_event is not None and align_channel is not None:
        raise BadRequest("align_channel", "align by an event or by a channel, not both")
    wanted = list(channels or DEFAULT_CHANNELS) + ([align_channel] if align_channel else [])
    a, a_cols, a_events = _record(session=session, run_id=None, flight_id=flight.id, channels=wanted)
    b, b_cols, b_events = _record(session=session, run_id=run_id, flight_id=flight_id, channels=wanted)
    if align_channel is not None and a_cols[ts.TIME].size * b_cols[ts.TIME].size > MAX_XCORR_PRODUCT:
        raise BadRequest(
            "align_channel",
            f"records of {a_cols[ts.TIME].size} and {b_cols[ts.TIME].size} samples are too long to align by "
            f"cross-correlation (product above {MAX_XCORR_PRODUCT:,}); align on an event instead",
        )
    try:
        c = compare(
            a_cols,
            b_cols,
            a_name=a.name,
            b_name=b.name,
            a_events=a_events,
            b_events=b_events,
            channels=channels,
            align_event=align_event,
            align_channel=align_channel,
            max_lag_s=max_lag_s,
        )
    except ValueError as exc:
        message = str(exc)
        field = (
            "align_event"
            if align_event is not None and "event" in message
            else "align_channel"
            if align_channel is not None and "align" in message
            else "channels"
        )
        raise BadRequest(field, message) from exc
    return Compared(comparison=c, a_cols=a_cols, b_cols=b_cols, a=a, b=b)
