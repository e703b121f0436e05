"""Runs: list/filter, detail, time series, report, export."""

from typing import Annotated, Any

from fastapi import APIRouter, Query
from fastapi.responses import Response, StreamingResponse

from backend.api.deps import MAX_ID, CurrentUser, DownloadUser, IdPath, OffsetQuery, SessionDep
from backend.campaigns.cache import document_cache
from backend.core.bigint import seed_as_string
from backend.core.errors import APIError, BadRequest
from backend.reports import service as reports
from backend.reports.schemas import REPORT_RESPONSES, ReportFormat
from backend.reports.views import report_response
from backend.runs import service
from backend.runs.export import EXPORT_RESPONSES, MEDIA, SUFFIX, ExportFormat, stream_export
from backend.runs.models import RunStatus
from backend.runs.schemas import (
    EventOut,
    RunDetail,
    RunDiagnosis,
    RunOut,
    RunPage,
    RunReport,
    RunSort,
    SortOrder,
    TimeseriesOut,
    TimeseriesPacked,
)
from backend.timeseries import service as ts
from backend.timeseries import stream
from backend.timeseries.stream import SeriesParams, SeriesQuery
from sim_worker.specs.common import Outcome, Phase

router = APIRouter(prefix="/runs", tags=["runs"])
# free text in a query: no control characters (no database stores NUL)
TEXT_PATTERN = r"^[^\x00-\x1f\x7f]+$"


@router.get("", response_model=RunPage)
def list_runs(
    session: SessionDep,
    _: CurrentUser,
    campaign_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
    fault_id: Annotated[str | None, Query(max_length=100, description="catalog id, or 'baseline'")] = None,
    fault_q: Annotated[
        str | None,
        Query(max_length=100, pattern=TEXT_PATTERN, description="part of a fault id, any case (`gps.`, `spoof`)"),
    ] = None,
    phase: Phase | None = None,
    outcome: Outcome | None = None,
    status: RunStatus | None = None,
    sort: Annotated[
        RunSort, Query(description="column to sort on; ties by id, runs without a value last")
    ] = RunSort.id,
    order: SortOrder = SortOrder.asc,
    offset: OffsetQuery = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> RunPage:
    """Runs filtered by campaign, fault (exact or part of its id), phase, outcome, status; sorted; paginated."""
    items, total = service.list_runs(
        session=session,
        campaign_id=campaign_id,
        fault_id=fault_id,
        fault_q=fault_q,
        sort=sort,
        order=order,
        phase=phase.value if phase else None,
        outcome=outcome.value if outcome else None,
        status=status.value if status else None,
        offset=offset,
        limit=limit,
    )
    return RunPage(items=[RunOut.model_validate(r) for r in items], total=total, offset=offset, limit=limit)


@router.get("/{run_id}", response_model=RunDetail)
def get_run(session: SessionDep, _: CurrentUser, run_id: IdPath) -> RunDetail:
    """A run: spec, seed, status, worker, timings, events, outcome, metrics, stored channels."""
    run = service.get_run(session=session, run_id=run_id)
    base = RunOut.model_validate(run).model_dump()
    return RunDetail(
        **base,
        spec=seed_as_string(run.spec),
        events=[EventOut.model_validate(e) for e in service.events_of(session=session, run_id=run_id)],
        channels=service.channel_names(session=session, run_id=run_id),
        extra=run.extra,
        tlog_bytes=service.tlog_size(session=session, run_id=run_id),
    )


@router.get(
    "/{run_id}/diagnosis",
    response_model=RunDiagnosis,
    responses={
        404: {"description": "no such run"},
        409: {"description": "the run has no analysis yet (not finished, failed or cancelled): `status`"},
    },
)
def get_diagnosis(session: SessionDep, _: CurrentUser, run_id: IdPath) -> RunDiagnosis:
    """The run's damage analysis: the judgement (component, mode, channel, evidence, prediction), its signature."""
    return service.run_diagnosis(session=session, run=service.get_run(session=session, run_id=run_id))


@router.get(
    "/{run_id}/tlog",
    response_class=Response,
    responses={200: {"content": {"application/octet-stream": {}}, "description": "the run's .tlog"}},
)
def get_tlog(session: SessionDep, _: CurrentUser, run_id: IdPath) -> Response:
    """A HIL run's MAVLink traffic (simulator <-> flight computer) as a `.tlog` (pymavlink, MAVExplorer, QGC)."""
    run = service.get_run(session=session, run_id=run_id)
    data = service.load_tlog(session=session, run_id=run.id)
    if data is None:
        raise APIError(404, f"run {run.id} has no tlog (only runs flown on a HIL bench keep one)", field="tlog")
    return Response(
        data,
        media_type="application/octet-stream",
        headers={"Content-Disposition": f'attachment; filename="run_{run.id}.tlog"'},
    )


@router.get("/{run_id}/timeseries", response_model=TimeseriesOut)
def get_timeseries(session: SessionDep, _: CurrentUser, run_id: IdPath, query: SeriesQuery) -> Response:
    """Channels of a run in [t0, t1], full resolution, or decimated to `max_points` per channel; streamed."""
    return _series(session, run_id, query, packed=False)


@router.get("/{run_id}/timeseries/packed", response_model=TimeseriesPacked)
def get_timeseries_packed(session: SessionDep, _: CurrentUser, run_id: IdPath, query: SeriesQuery) -> Response:
    """The time series of `GET /runs/{id}/timeseries`, each array as integer steps (`PackedArray`): the same
    values bit for bit, a fraction of the bytes and encoding time (the run-analysis page reads this)."""
    return _series(session, run_id, query, packed=True)


def _series(session: SessionDep, run_id: int, query: SeriesParams, *, packed: bool) -> Response:
    run = service.get_run(session=session, run_id=run_id)
    stored = service.channel_names(session=session, run_id=run.id)
    keep = None
    if run.status in (RunStatus.completed.value, RunStatus.failed.value):
        # its series were stored with its final status in one transaction: they change only with that state
        # (the database in the slot: tests, and a re-pointed process, reuse ids on another database)
        slot = (str(session.get_bind().engine.url), "run series", run.id)
        keep = stream.Keep(document_cache(), slot, (run.status, run.finished_at, run.attempt, run.n_samples))
    return stream.series_response(owner="run_id", owner_id=run.id, stored=stored, query=query, packed=packed, keep=keep)


@router.get("/{run_id}/report", response_model=RunReport, responses=REPORT_RESPONSES)
def get_report(
    session: SessionDep, _: DownloadUser, run_id: IdPath, format: ReportFormat = ReportFormat.json
) -> RunReport | Response:
    """A run's damage report: as JSON its outcome, metrics, baseline figures, events, channel stats; as html or
    pdf the document (judgement and evidence, damage against limits, state figures, timeline, how to reproduce)."""
    run = service.get_run(session=session, run_id=run_id)
    if format is ReportFormat.json:
        return service.run_report(session=session, run=run)
    if format is ReportFormat.csv:
        raise BadRequest("format", "format: csv is for campaign reports; a run's report is json, html or pdf")
    body = reports.run_report_file(session=session, run=run, fmt=format)
    return report_response(body, fmt=format, name=f"run_{run.id}_report")


@router.get("/{run_id}/export", response_class=StreamingResponse, responses=EXPORT_RESPONSES)
def export_run(
    session: SessionDep, _: DownloadUser, run_id: IdPath, format: ExportFormat = ExportFormat.csv
) -> StreamingResponse:
    """The run's time series as a file (csv, parquet, hdf5, mat), streamed."""
    run = service.get_run(session=session, run_id=run_id)
    meta = service.run_meta(run)
    cols = ts.load_columns(session=session, run_id=run.id)

    def loader() -> Any:
        yield meta, cols

    name = f"run_{run.id}.{SUFFIX[format]}"
    return StreamingResponse(
        stream_export(format, loader),
        media_type=MEDIA[format],
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
