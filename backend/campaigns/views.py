"""Campaigns: create from a spec, list, get, start, cancel, clone, delete, report, export."""

from typing import Annotated, Any

from fastapi import APIRouter, Body, Query
from fastapi.responses import Response, StreamingResponse
from sqlalchemy import select
from starlette.background import BackgroundTask

from backend import flows
from backend.api.deps import AuditDep, CurrentUser, DownloadUser, IdPath, OffsetQuery, OperatorUser, SessionDep
from backend.campaigns import service
from backend.campaigns.cache import cached_json
from backend.campaigns.models import Campaign, CampaignStatus
from backend.campaigns.schemas import (
    CampaignDetail,
    CampaignOut,
    CampaignPage,
    CampaignReport,
    CancelBody,
    Progress,
    SpecCheck,
)
from backend.core.bigint import seed_as_string
from backend.core.db import new_session
from backend.reports import service as reports
from backend.reports.schemas import DATASET_RESPONSES, REPORT_RESPONSES, ZIP, DatasetFormat, ReportFormat
from backend.reports.views import report_response
from backend.runs import service as runs_service
from backend.runs.export import EXPORT_RESPONSES, MEDIA, SUFFIX, ExportFormat, stream_export
from backend.runs.models import Run
from backend.runs.schemas import CampaignDiagnosis
from backend.timeseries import service as ts
from sim_worker.datasets.export import MAX_WINDOW_S

router = APIRouter(prefix="/campaigns", tags=["campaigns"])

QUEUE_PATTERN = r"^(sitl|hil\.[A-Za-z0-9_-]+)$"


def _out(session: Any, c: Campaign, detail: bool = False, progress: Progress | None = None) -> CampaignOut:
    base = CampaignOut.model_validate(c)
    base.progress = progress or service.progress(session=session, campaign_id=c.id)
    if detail:
        return CampaignDetail(**base.model_dump(), description=c.description, spec=seed_as_string(c.spec))
    return base


@router.post("", response_model=CampaignDetail, status_code=201)
def create_campaign(
    session: SessionDep,
    user: OperatorUser,
    spec: Annotated[dict[str, Any], Body(description="a campaign spec, as for `uavsim campaign run`")],
    audit: AuditDep,
    queue: Annotated[str, Query(pattern=QUEUE_PATTERN, description="sitl or hil.<bench>")] = "sitl",
    start: bool = False,
) -> CampaignOut:
    """Create a campaign from a spec (validated against the catalog); `start=true` queues it at once."""
    campaign = flows.create_campaign(session=session, data=spec, queue=queue, user=user, start=start)
    audit("campaign.create", target_type="campaign", target_id=campaign.id, name=campaign.name, runs=campaign.n_runs)
    if start:
        audit("campaign.start", target_type="campaign", target_id=campaign.id)
    return _out(session, campaign, detail=True)


@router.post("/validate", response_model=SpecCheck)
def validate_campaign(_: CurrentUser, spec: Annotated[dict[str, Any], Body()]) -> SpecCheck:
    """Validate a spec without storing it."""
    return SpecCheck(valid=True, spec=service.validate_spec(data=spec))


@router.get("", response_model=CampaignPage)
def list_campaigns(
    session: SessionDep,
    _: CurrentUser,
    status: CampaignStatus | None = None,
    q: Annotated[str | None, Query(max_length=200, description="name contains")] = None,
    offset: OffsetQuery = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
) -> CampaignPage:
    """Campaigns, newest first, filtered by status and name."""
    items, total = service.list_campaigns(
        session=session, status=status.value if status else None, q=q, offset=offset, limit=limit
    )
    progress = service.progress_of(session=session, campaign_ids=[c.id for c in items])  # one query per page
    page = [_out(session, c, progress=progress[c.id]) for c in items]
    return CampaignPage(items=page, total=total, offset=offset, limit=limit)


@router.get("/{campaign_id}", response_model=CampaignDetail)
def get_campaign(session: SessionDep, _: CurrentUser, campaign_id: IdPath) -> CampaignOut:
    """A campaign with status, progress counts and spec."""
    return _out(session, service.get_campaign(session=session, campaign_id=campaign_id), detail=True)


@router.post("/{campaign_id}/start", response_model=CampaignOut)
def start_campaign(session: SessionDep, _: OperatorUser, campaign_id: IdPath, audit: AuditDep) -> CampaignOut:
    """Queue a draft campaign's runs."""
    c = service.get_campaign(session=session, campaign_id=campaign_id)
    audit("campaign.start", target_type="campaign", target_id=c.id)
    c = flows.start_campaign(session=session, campaign=c)
    return _out(session, c)


@router.post("/{campaign_id}/cancel", response_model=CampaignOut)
def cancel_campaign(
    session: SessionDep, _: OperatorUser, campaign_id: IdPath, audit: AuditDep, body: CancelBody | None = None
) -> CampaignOut:
    """Cancel a campaign: queued and running runs are revoked and recorded as cancelled."""
    c = service.get_campaign(session=session, campaign_id=campaign_id)
    reason = (body or CancelBody()).reason
    audit("campaign.cancel", target_type="campaign", target_id=c.id, reason=reason)
    c = flows.cancel_campaign(session=session, campaign=c, reason=reason)
    return _out(session, c)


@router.post("/{campaign_id}/clone", response_model=CampaignDetail, status_code=201)
def clone_campaign(session: SessionDep, user: OperatorUser, campaign_id: IdPath, audit: AuditDep) -> CampaignOut:
    """A new draft from the same spec."""
    c = flows.clone_campaign(
        session=session, campaign=service.get_campaign(session=session, campaign_id=campaign_id), user=user
    )
    audit("campaign.clone", target_type="campaign", target_id=c.id, cloned_from=campaign_id)
    return _out(session, c, detail=True)


@router.delete("/{campaign_id}", status_code=204)
def delete_campaign(session: SessionDep, _: OperatorUser, campaign_id: IdPath, audit: AuditDep) -> None:
    """Delete a campaign that is not queued or running."""
    c = service.get_campaign(session=session, campaign_id=campaign_id)
    service.delete_campaign(session=session, campaign=c)
    audit("campaign.delete", target_type="campaign", target_id=c.id, name=c.name)


@router.get("/{campaign_id}/report", response_model=CampaignReport, responses=REPORT_RESPONSES)
def campaign_report(
    session: SessionDep,
    _: DownloadUser,
    campaign_id: IdPath,
    format: ReportFormat = ReportFormat.json,
    cell_runs: Annotated[
        int, Query(ge=0, le=service.MAX_CELL_RUNS, description="runs each JSON matrix cell lists, the first by id")
    ] = service.CELL_RUNS,
    baseline_runs: Annotated[
        int, Query(ge=0, le=service.MAX_CELL_RUNS, description="baselines the JSON report lists, the first by id")
    ] = service.CELL_RUNS,
) -> CampaignReport | Response:
    """As JSON the fault x phase -> outcome matrix with the figures behind every cell; as html or pdf the
    campaign report (cells with 95 % intervals, sensitivity curves, diagnosis, a summary per fault); csv: its
    tables as a zip."""
    c = service.get_campaign(session=session, campaign_id=campaign_id)
    if format is ReportFormat.json:
        body = cached_json(
            session=session,
            campaign=c,
            kind="report",
            key=(cell_runs, baseline_runs),
            build=lambda: service.campaign_report(
                session=session, campaign=c, cell_runs=cell_runs, baseline_runs=baseline_runs
            ),
        )
        return Response(body, media_type="application/json")
    body = reports.campaign_report_file(session=session, campaign=c, fmt=format)
    return report_response(body, fmt=format, name=f"campaign_{c.id}_report")


@router.get("/{campaign_id}/dataset", response_class=StreamingResponse, responses=DATASET_RESPONSES)
def campaign_dataset(
    session: SessionDep,
    _: DownloadUser,
    campaign_id: IdPath,
    format: DatasetFormat = DatasetFormat.parquet,
    window_s: Annotated[
        float | None,
        Query(gt=0, le=MAX_WINDOW_S, allow_inf_nan=False, description="also cut fixed windows this long, s"),
    ] = None,
) -> StreamingResponse:
    """The campaign's completed runs as a labelled fault data set (docs/datasets.md): a zip of per-run
    observables with per-sample labels, run metadata, optional windows, seed splits and a data card; streamed."""
    c = service.get_campaign(session=session, campaign_id=campaign_id)
    reports.check_dataset(session=session, campaign=c)
    scratch = reports.new_scratch()
    return StreamingResponse(
        reports.stream_dataset(scratch=scratch, campaign_id=c.id, spec=c.spec, fmt=format, window_s=window_s),
        background=BackgroundTask(reports.remove_scratch, scratch),
        media_type=ZIP,
        headers={"Content-Disposition": f'attachment; filename="campaign_{c.id}_dataset_{format.value}.zip"'},
    )


@router.get(
    "/{campaign_id}/diagnosis", response_model=CampaignDiagnosis, responses={404: {"description": "no such campaign"}}
)
def campaign_diagnosis(session: SessionDep, _: CurrentUser, campaign_id: IdPath) -> Response:
    """Diagnosis scores from the runs' stored judgements: accuracies, delays, false alarms, confusion matrices."""
    c = service.get_campaign(session=session, campaign_id=campaign_id)
    body = cached_json(
        session=session,
        campaign=c,
        kind="diagnosis",
        build=lambda: runs_service.campaign_diagnosis(session=session, campaign_id=c.id, campaign_name=c.name),
    )
    return Response(body, media_type="application/json")


@router.get("/{campaign_id}/export", response_class=StreamingResponse, responses=EXPORT_RESPONSES)
def export_campaign(
    session: SessionDep, _: DownloadUser, campaign_id: IdPath, format: ExportFormat = ExportFormat.csv
) -> StreamingResponse:
    """Every run's time series in one file (a run_id column, or one group per run), streamed."""
    c = service.get_campaign(session=session, campaign_id=campaign_id)
    run_ids = list(session.scalars(select(Run.id).where(Run.campaign_id == c.id, Run.n_samples > 0).order_by(Run.id)))
    campaign_meta = {"campaign_id": c.id, "name": c.name, "spec": c.spec}

    def loader() -> Any:
        with new_session() as s:  # the streaming body outlives the request's session
            for rid in run_ids:
                run = s.get(Run, rid)
                if run is not None:
                    yield runs_service.run_meta(run), ts.load_columns(session=s, run_id=rid)

    return StreamingResponse(
        stream_export(format, loader, campaign=campaign_meta),
        media_type=MEDIA[format],
        headers={"Content-Disposition": f'attachment; filename="campaign_{c.id}.{SUFFIX[format]}"'},
    )
