"""Flights: upload a real flight log, list and search, detail, time series, compare and its report, delete."""

import tempfile
from enum import StrEnum
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, File, Form, Query, UploadFile
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from backend.api.deps import (
    MAX_ID,
    AuditDep,
    CurrentUser,
    DownloadUser,
    IdPath,
    OffsetQuery,
    OperatorUser,
    SessionDep,
)
from backend.core.config import get_settings
from backend.core.errors import BadRequest, ErrorBody
from backend.flights import service, upload
from backend.flights.schemas import FlightDetail, FlightPage, FlightTimeseriesOut
from backend.reports import service as reports
from backend.reports.schemas import HTML, PDF, ReportFormat
from backend.reports.views import report_response
from backend.timeseries import service as ts
from backend.timeseries import stream
from backend.timeseries.stream import SeriesQuery
from sim_worker.diagnosis.observables import OBSERVABLE_NAMES
from sim_worker.flights.compare import Comparison
from sim_worker.flights.record import SourceFormat

router = APIRouter(prefix="/flights", tags=["flights"])

NAME_PATTERN = r"^[^\x00-\x1f\x7f]+$"
UPLOAD_RESPONSES: dict[int | str, dict[str, object]] = {
    409: {"model": ErrorBody, "description": "the same file (by SHA-256) is stored already: `file`"},
    413: {"model": ErrorBody, "description": "larger than UAVSIM_MAX_FLIGHT_UPLOAD_BYTES: `body`"},
    422: {"model": ErrorBody, "description": "not a log the importer reads, or one lacking what it needs: `file`"},
}


@router.post("", response_model=FlightDetail, status_code=201, responses=UPLOAD_RESPONSES)
async def upload_flight(
    session: SessionDep,
    user: OperatorUser,
    audit: AuditDep,
    file: Annotated[UploadFile, File(description="the log: PX4 ULog, DataFlash .bin, MAVLink .tlog, CSV, Parquet")],
    mapping: Annotated[UploadFile | None, File(description="column mapping (CSV/Parquet; optional for logs)")] = None,
    name: Annotated[str | None, Form(min_length=1, max_length=200, pattern=NAME_PATTERN)] = None,
) -> FlightDetail:
    """Import a flight log: its format is read from its content, the import runs off the event loop, and the
    flight and its series are stored together or not at all."""
    settings = get_settings()
    with tempfile.TemporaryDirectory(prefix="uavsim-flight-") as tmp:
        path, fmt = await upload.save_log(file, Path(tmp))
        mapping_path = await upload.save_mapping(mapping, Path(tmp)) if mapping is not None else None
        record = await run_in_threadpool(
            service.read_log,
            path=path,
            mapping_path=mapping_path,
            name=name or upload.default_name(file.filename),
            max_samples=settings.MAX_FLIGHT_SAMPLES,
        )

    def store() -> FlightDetail:  # database work, off the event loop as well
        row = service.store_flight(session=session, record=record, user=user)
        audit("flight.upload", target_type="flight", target_id=row.id, name=row.name, format=fmt, sha256=row.sha256)
        return service.flight_detail(session=session, row=row)

    return await run_in_threadpool(store)


@router.get("", response_model=FlightPage)
def list_flights(
    session: SessionDep,
    _: CurrentUser,
    q: Annotated[str | None, Query(max_length=200, description="name contains, or file SHA-256 starts with")] = None,
    source_format: SourceFormat | None = None,
    offset: OffsetQuery = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
) -> FlightPage:
    """Flights, newest first, filtered by name and format."""
    rows, total = service.list_flights(session=session, q=q, source_format=source_format, offset=offset, limit=limit)
    return FlightPage(items=service.flights_out(session=session, rows=rows), total=total, offset=offset, limit=limit)


@router.get("/{flight_id}", response_model=FlightDetail)
def get_flight(session: SessionDep, _: CurrentUser, flight_id: IdPath) -> FlightDetail:
    """A flight: format, extent, channels and the raw message each came from, vehicle, warnings, events."""
    return service.flight_detail(session=session, row=service.get_flight(session=session, flight_id=flight_id))


@router.get("/{flight_id}/timeseries", response_model=FlightTimeseriesOut)
def get_timeseries(session: SessionDep, _: CurrentUser, flight_id: IdPath, query: SeriesQuery) -> Response:
    """Channels of a flight in [t0, t1], full resolution, or decimated to `max_points` per channel; streamed
    (the parameters and shape of a run's time series)."""
    row = service.get_flight(session=session, flight_id=flight_id)
    stored = ts.channel_names(session=session, flight_id=row.id)
    return stream.series_response(owner="flight_id", owner_id=row.id, stored=stored, query=query, packed=False)


RunIdQuery = Annotated[int | None, Query(ge=1, le=MAX_ID, description="compare with this run")]
OtherFlightQuery = Annotated[int | None, Query(alias="flight_id", ge=1, le=MAX_ID, description="or with this flight")]
CompareChannelsQuery = Annotated[
    str | None, Query(max_length=2_000, description="comma-separated observables; the core's default set")
]
AlignEventQuery = Annotated[
    str | None,
    Query(min_length=1, max_length=100, pattern=NAME_PATTERN, description="'kind:name' or a phase, e.g. level"),
]
AlignChannelQuery = Annotated[
    str | None, Query(max_length=100, description="align by the cross-correlation of this channel")
]
MaxLagQuery = Annotated[float, Query(gt=0, le=600, allow_inf_nan=False)]
COMPARE_RESPONSES: dict[int | str, dict[str, object]] = {
    404: {"model": ErrorBody, "description": "no such flight, run or other flight"},
    409: {"model": ErrorBody, "description": "the run has no stored series yet: `run_id`"},
    422: {"model": ErrorBody, "description": "a bad choice of record, channel or alignment, named"},
}


class ValidationReportFormat(StrEnum):
    """The validation report as a self-contained HTML page (prints to PDF cleanly) or as a PDF."""

    html = "html"
    pdf = "pdf"


@router.get(
    "/{flight_id}/compare",
    response_model=Comparison,
    responses=COMPARE_RESPONSES,
)
def compare_flight(
    session: SessionDep,
    _: CurrentUser,
    flight_id: IdPath,
    run_id: RunIdQuery = None,
    other_flight_id: OtherFlightQuery = None,
    channels: CompareChannelsQuery = None,
    align_event: AlignEventQuery = None,
    align_channel: AlignChannelQuery = None,
    max_lag_s: MaxLagQuery = 60.0,
) -> Comparison:
    """The flight (A, the reference) against a run or another flight (B), aligned by an event, by
    cross-correlation or not at all: per channel RMSE, max error, correlation and Theil's U."""
    row = service.get_flight(session=session, flight_id=flight_id)
    names = compare_channels(channels, field="channels")
    if align_channel is not None:
        compare_channels(align_channel, field="align_channel")
    return service.compare_records(
        session=session,
        flight=row,
        run_id=run_id,
        flight_id=other_flight_id,
        channels=names,
        align_event=align_event,
        align_channel=align_channel,
        max_lag_s=max_lag_s,
    ).comparison


@router.get(
    "/{flight_id}/compare/report",
    responses={
        200: {
            "content": {HTML: {}, PDF: {}},
            "description": "format=html (text/html): the validation report with its figures inline; pdf: the same",
        },
        **COMPARE_RESPONSES,
    },
    response_class=Response,
)
def compare_report(
    session: SessionDep,
    _: DownloadUser,
    flight_id: IdPath,
    run_id: RunIdQuery = None,
    other_flight_id: OtherFlightQuery = None,
    channels: CompareChannelsQuery = None,
    align_event: AlignEventQuery = None,
    align_channel: AlignChannelQuery = None,
    max_lag_s: MaxLagQuery = 60.0,
    format: ValidationReportFormat = ValidationReportFormat.html,
) -> Response:
    """The validation report of the compare route's comparison (same parameters): the inputs, the alignment,
    per-channel RMSE, max error, correlation and Theil's U with what they mean, an overlay per channel."""
    row = service.get_flight(session=session, flight_id=flight_id)
    names = compare_channels(channels, field="channels")
    if align_channel is not None:
        compare_channels(align_channel, field="align_channel")
    compared = service.compare_records(
        session=session, flight=row, run_id=run_id, flight_id=other_flight_id, channels=names,
        align_event=align_event, align_channel=align_channel, max_lag_s=max_lag_s,
    )  # fmt: skip
    fmt = ReportFormat(format.value)
    body = reports.flight_compare_report_file(compared=compared, fmt=fmt)
    other = f"run_{run_id}" if run_id is not None else f"flight_{other_flight_id}"
    return report_response(body, fmt=fmt, name=f"flight_{row.id}_vs_{other}_validation")


def compare_channels(raw: str | None, *, field: str) -> list[str] | None:
    """A comma-separated list of observables (422 naming `field` and the unknown one)."""
    if raw is None or not raw.strip():
        return None
    names = [c.strip() for c in raw.split(",") if c.strip()]
    for c in names:
        if c not in OBSERVABLE_NAMES or c == ts.TIME:
            raise BadRequest(field, f"{c!r} is not an observable channel (docs/diagnosis.md §1)")
    return names


@router.delete("/{flight_id}", status_code=204)
def delete_flight(session: SessionDep, _: OperatorUser, flight_id: IdPath, audit: AuditDep) -> None:
    """Delete a flight and its series."""
    row = service.get_flight(session=session, flight_id=flight_id)
    audit("flight.delete", target_type="flight", target_id=row.id, name=row.name, sha256=row.sha256)
    service.delete_flight(session=session, row=row)
