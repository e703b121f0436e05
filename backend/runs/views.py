"""Runs: list/filter, detail, time series, report, export."""

import json
from typing import Annotated, Any, Literal

import numpy as np
from fastapi import APIRouter, Query
from fastapi.responses import Response, StreamingResponse

from backend.api.deps import MAX_ID, CurrentUser, IdPath, OffsetQuery, SessionDep
from backend.core.errors import APIError, BadRequest
from backend.runs import service
from backend.runs.export import EXPORT_RESPONSES, MEDIA, SUFFIX, ExportFormat, stream_export
from backend.runs.models import RunStatus
from backend.runs.schemas import EventOut, RunDetail, RunOut, RunPage, RunReport, TimeseriesOut
from backend.timeseries import service as ts
from sim_worker.specs.common import Outcome, Phase

router = APIRouter(prefix="/runs", tags=["runs"])


@router.get("", response_model=RunPage)
def list_runs(
    session: SessionDep,
    _: CurrentUser,
    campaign_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
    fault_id: Annotated[str | None, Query(description="catalog id, or 'baseline'")] = None,
    phase: Phase | None = None,
    outcome: Outcome | None = None,
    status: RunStatus | None = None,
    offset: OffsetQuery = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> RunPage:
    """Runs filtered by campaign, fault, phase, outcome, status; paginated."""
    items, total = service.list_runs(
        session=session,
        campaign_id=campaign_id,
        fault_id=fault_id,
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
        spec=run.spec,
        events=[EventOut.model_validate(e) for e in service.events_of(session=session, run_id=run_id)],
        channels=service.channel_names(session=session, run_id=run_id),
        extra=run.extra,
        tlog_bytes=service.tlog_size(session=session, run_id=run_id),
    )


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


def _floats(a: np.ndarray) -> list[Any]:
    f = np.asarray(a, dtype=np.float64)
    if np.all(np.isfinite(f)):
        return f.tolist()
    return [None if not np.isfinite(v) else v for v in f.tolist()]


@router.get("/{run_id}/timeseries", response_model=TimeseriesOut)
def get_timeseries(
    session: SessionDep,
    _: CurrentUser,
    run_id: IdPath,
    channels: Annotated[str | None, Query(description="comma-separated channel names; all when absent")] = None,
    t0: float | None = None,
    t1: float | None = None,
    max_points: Annotated[int | None, Query(ge=3, le=1_000_000)] = None,
    method: Literal["lttb", "minmax"] = "lttb",
) -> Response:
    """Channels of a run in [t0, t1], full resolution, or decimated to `max_points` per channel."""
    run = service.get_run(session=session, run_id=run_id)
    if t0 is not None and t1 is not None and t1 < t0:
        raise BadRequest("t1", f"t1 ({t1}) is before t0 ({t0})")
    names = ts.parse_channels(channels, service.channel_names(session=session, run_id=run.id))
    cols = ts.load_columns(session=session, run_id=run.id, channels=names)
    out: dict[str, Any] = {
        "run_id": run.id,
        "method": method if max_points else "full",
        "max_points": max_points,
        "n_total": 0,
        "t0": t0,
        "t1": t1,
        "channels": {},
    }
    if ts.TIME in cols:
        t = cols.pop(ts.TIME)
        sl = ts.window(t, t0, t1)
        tw = t[sl]
        out["n_total"] = int(tw.shape[0])
        t_list = _floats(tw) if not max_points else None
        for name, values in cols.items():
            yw = values[sl]
            if max_points:
                idx = ts.downsample(tw, yw, n_out=max_points, method=method)
                out["channels"][name] = {"t_s": _floats(tw[idx]), "values": _floats(yw[idx])}
            else:
                out["channels"][name] = {"t_s": t_list, "values": _floats(yw)}
    return Response(json.dumps(out, separators=(",", ":")), media_type="application/json")


@router.get("/{run_id}/report", response_model=RunReport)
def get_report(session: SessionDep, _: CurrentUser, run_id: IdPath) -> RunReport:
    """A run's damage report: outcome, metrics, baseline figures, events, channel stats."""
    run = service.get_run(session=session, run_id=run_id)
    return service.run_report(session=session, run=run)


@router.get("/{run_id}/export", response_class=StreamingResponse, responses=EXPORT_RESPONSES)
def export_run(
    session: SessionDep, _: CurrentUser, run_id: IdPath, format: ExportFormat = ExportFormat.csv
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
