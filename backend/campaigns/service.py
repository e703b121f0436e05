"""Campaigns: validate a spec, store it expanded into runs, query, progress, report. Database work only.

Starting, cancelling and advancing campaigns span the runs and the task queue: `backend.flows`.
"""

import math
from typing import Any

from pydantic import TypeAdapter
from sqlalchemy import Row, case, func, null, select, type_coerce
from sqlalchemy.orm import Session

from backend.auth.models import User
from backend.campaigns.models import FINAL_CAMPAIGN, Campaign, CampaignStatus
from backend.campaigns.schemas import (
    BaselineRun,
    CampaignReport,
    CellRun,
    FigureRange,
    MatrixCell,
    Progress,
    SensitivityCurveOut,
)
from backend.core.config import get_settings
from backend.core.db import utcnow
from backend.core.errors import BadRequest, Conflict, NotFound
from backend.core.types import JSONType
from backend.runs.models import FINAL_RUN, METRIC_COLUMNS, Run, RunStatus
from sim_worker.campaign.expand import expand_campaign
from sim_worker.campaign.load import SpecError, campaign_from_data
from sim_worker.campaign.report import fault_phase_matrix
from sim_worker.campaign.statistics import CURVE_METRICS, sensitivity_curves
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.common import Outcome

NO_PHASE = "-"  # the matrix column of runs whose onset is not tied to a phase


def _spec_error(exc: SpecError) -> BadRequest:
    return BadRequest(exc.field or "body", exc.message)


def validate_spec(*, data: Any) -> CampaignSpec:
    """Validate a campaign spec (plain JSON data) against the contract, the run-count limit
    (UAVSIM_MAX_CAMPAIGN_RUNS, counted before anything is expanded) and the fault catalog; a critical-amplitude
    search is refused (422 naming the line's `critical`)."""
    try:
        spec = campaign_from_data(data, max_runs=get_settings().MAX_CAMPAIGN_RUNS)
    except SpecError as exc:
        raise _spec_error(exc) from None
    searched = spec.searched_lines()
    if searched:  # refused, not ignored: the service's task queue has no search rounds yet
        raise BadRequest(
            f"faults[{searched[0]}].critical",
            "the critical-amplitude search runs with `uavsim campaign run` only; the service cannot run it yet",
        )
    return spec


def create_campaign(*, session: Session, spec: CampaignSpec, queue: str, user: User | None = None) -> Campaign:
    """Store a validated spec expanded into its runs (status draft)."""
    try:
        planned = expand_campaign(spec)
    except SpecError as exc:
        raise _spec_error(exc) from None
    campaign = Campaign(
        name=spec.name,
        description=spec.description,
        spec=spec.model_dump(mode="json"),
        queue=queue,
        n_runs=len(planned),
        created_by_id=user.id if user is not None else None,
    )
    session.add(campaign)
    session.flush()
    by_key: dict[str, Run] = {}
    for p in planned:
        fault = p.fault if p.fault is None else dict(p.fault)
        run = Run(
            campaign_id=campaign.id,
            key=p.id,
            is_baseline=fault is None,
            fault_id=fault.get("id") if fault else None,
            fault=fault,
            phase=str(p.phase) if p.phase is not None else None,
            repetition=int(p.repetition),
            seed=int(p.run.seed),
            spec=p.run.model_dump(mode="json"),
            status=RunStatus.pending.value,
        )
        session.add(run)
        by_key[p.id] = run
    session.flush()
    for p in planned:
        if p.baseline_id is not None and p.baseline_id in by_key:
            by_key[p.id].baseline_run_id = by_key[p.baseline_id].id
    session.flush()
    return campaign


def find_campaign(*, session: Session, campaign_id: int, for_update: bool = False) -> Campaign | None:
    """The campaign `campaign_id` (its row locked on PostgreSQL with `for_update`), if it exists."""
    stmt = select(Campaign).where(Campaign.id == campaign_id)
    if for_update and session.get_bind().dialect.name == "postgresql":
        stmt = stmt.with_for_update()
    return session.scalar(stmt)


def get_campaign(*, session: Session, campaign_id: int) -> Campaign:
    """The campaign `campaign_id`, else 404."""
    campaign = find_campaign(session=session, campaign_id=campaign_id)
    if campaign is None:
        raise NotFound("campaign", campaign_id)
    return campaign


def progress_of(*, session: Session, campaign_ids: list[int]) -> dict[int, Progress]:
    """Run counts by status and by outcome of each campaign, in one query for them all."""
    by_status: dict[int, dict[str, int]] = {cid: {s.value: 0 for s in RunStatus} for cid in campaign_ids}
    outcomes: dict[int, dict[str, int]] = {cid: {} for cid in campaign_ids}
    if campaign_ids:
        rows = session.execute(
            select(Run.campaign_id, Run.status, Run.outcome, func.count())
            .where(Run.campaign_id.in_(campaign_ids))
            .group_by(Run.campaign_id, Run.status, Run.outcome)
        )
        for cid, status, outcome, n in rows:
            by_status[cid][status] = by_status[cid].get(status, 0) + int(n)
            if outcome is not None:
                outcomes[cid][str(outcome)] = outcomes[cid].get(str(outcome), 0) + int(n)
    return {
        cid: Progress(
            **counts,
            total=sum(counts.values()),
            done=sum(counts[s.value] for s in FINAL_RUN),
            outcomes=outcomes[cid],
        )
        for cid, counts in by_status.items()
    }


def progress(*, session: Session, campaign_id: int) -> Progress:
    """Run counts by status and by outcome."""
    return progress_of(session=session, campaign_ids=[campaign_id])[campaign_id]


def list_campaigns(
    *, session: Session, status: str | None = None, q: str | None = None, offset: int = 0, limit: int = 50
) -> tuple[list[Campaign], int]:
    """Campaigns filtered by status and name, newest first, one page, and the total."""
    stmt = select(Campaign)
    if status is not None:
        stmt = stmt.where(Campaign.status == status)
    if q:
        stmt = stmt.where(Campaign.name.ilike(f"%{q}%"))
    total = session.scalar(select(func.count()).select_from(stmt.subquery())) or 0
    rows = session.scalars(stmt.order_by(Campaign.id.desc()).offset(offset).limit(limit))
    return list(rows), int(total)


def mark_queued(*, campaign: Campaign) -> None:
    """A draft campaign is started (409 for any other state)."""
    if campaign.status != CampaignStatus.draft.value:
        raise Conflict(f"campaign {campaign.id} is {campaign.status}; only a draft can be started")
    campaign.status = CampaignStatus.queued.value
    campaign.started_at = utcnow()


def mark_cancelled(*, campaign: Campaign, reason: str) -> None:
    """Cancel a campaign that has not finished (409 when it has)."""
    if campaign.status in FINAL_CAMPAIGN:
        raise Conflict(f"campaign {campaign.id} is already {campaign.status}")
    campaign.status = CampaignStatus.cancelled.value
    campaign.cancel_reason = reason
    campaign.finished_at = utcnow()


def derive_status(*, session: Session, campaign: Campaign) -> None:
    """The campaign's status from its runs (running, completed, failed), unless it is a draft or cancelled."""
    if campaign.status in (CampaignStatus.draft.value, CampaignStatus.cancelled.value):
        return
    p = progress(session=session, campaign_id=campaign.id)
    if p.total and p.done == p.total:
        campaign.status = (CampaignStatus.failed if p.failed else CampaignStatus.completed).value
        campaign.finished_at = campaign.finished_at or utcnow()
    elif p.running or p.done:
        campaign.status = CampaignStatus.running.value


def delete_campaign(*, session: Session, campaign: Campaign) -> None:
    """Delete a campaign that is not queued or running, with its runs and data."""
    if campaign.status in (CampaignStatus.queued.value, CampaignStatus.running.value):
        raise Conflict(f"campaign {campaign.id} is {campaign.status}; cancel it before deleting")
    session.delete(campaign)


# the figures a matrix cell summarises: the indexed metrics but the flags and the flight time
_REPORT_METRICS = tuple(m for m in METRIC_COLUMNS if m not in ("impact", "flight_time_s"))


def _outcome(value: str | None) -> Outcome | None:
    return Outcome(value) if value else None


# the columns the report reads, as plain rows: not the runs' specs, analyses or extras, nor the fault runs' metrics
# documents (their curves read the indexed copies); decoding that JSON and building ORM objects for every run
# of a 10,000-run campaign was most of the report's time (docs/deploy.md "Scale")
_REPORT_COLUMNS = (
    Run.id,
    Run.key,
    Run.is_baseline,
    Run.fault_id,
    Run.fault,
    Run.phase,
    Run.status,
    Run.outcome,
    type_coerce(case((Run.is_baseline, Run.metrics), else_=null()), JSONType).label("metrics"),
    *(getattr(Run, m) for m in _REPORT_METRICS),
)


_CELL_RUNS = TypeAdapter(list[CellRun])
# runs a report cell (and the baselines' list) holds by default: a 10,000-run campaign's cells hold hundreds each,
# and its baselines hundreds with their metrics; /runs pages through them
CELL_RUNS = 50
MAX_CELL_RUNS = 1_000


def campaign_report(
    *, session: Session, campaign: Campaign, cell_runs: int = CELL_RUNS, baseline_runs: int = CELL_RUNS
) -> CampaignReport:
    """The matrix fault x phase -> outcome (worst over repetitions/magnitudes) with the figures per cell, listing
    each cell's first `cell_runs` runs and the first `baseline_runs` baselines."""
    runs = session.execute(select(*_REPORT_COLUMNS).where(Run.campaign_id == campaign.id).order_by(Run.id)).all()
    faulted = [r for r in runs if not r.is_baseline]
    baselines = [r for r in runs if r.is_baseline]
    matrix = fault_phase_matrix((r.fault_id or "?", r.phase or NO_PHASE, _outcome(r.outcome)) for r in faulted)
    members: dict[tuple[str, str], list[Row[Any]]] = {}
    for r in faulted:
        members.setdefault((r.fault_id or "?", r.phase or NO_PHASE), []).append(r)
    cells: dict[str, dict[str, MatrixCell]] = {}
    for fid, row in matrix.worst.items():
        cells[fid] = {}
        for phase, worst in row.items():
            in_cell = members[(fid, phase)]
            figures: dict[str, FigureRange] = {}
            for m in _REPORT_METRICS:
                vs = [float(v) for r in in_cell if (v := getattr(r, m)) is not None]
                if vs:
                    figures[m] = FigureRange(min=min(vs), max=max(vs), mean=sum(vs) / len(vs))
            # the cell's runs validated as one list, not a model built in Python per run
            listed = [
                {"run_id": r.id, "status": r.status, "outcome": r.outcome, "params": (r.fault or {}).get("params")}
                for r in in_cell[:cell_runs]
            ]
            cells[fid][phase] = MatrixCell(
                outcome=worst,
                outcomes={o.value: n for o, n in matrix.counts[fid][phase].items()},
                n_runs=len(in_cell),
                n_done=sum(1 for r in in_cell if r.outcome is not None),
                runs=_CELL_RUNS.validate_python(listed),
                figures=figures,
            )
    return CampaignReport(
        campaign_id=campaign.id,
        name=campaign.name,
        status=CampaignStatus(campaign.status),
        progress=progress(session=session, campaign_id=campaign.id),
        faults=list(matrix.worst),  # catalog order, as the matrix holds them
        phases=matrix.phases,
        matrix=matrix.worst,
        cells=cells,
        n_baselines=len(baselines),
        baselines=[
            BaselineRun.model_validate(
                {"run_id": r.id, "key": r.key, "status": r.status, "outcome": r.outcome, "metrics": r.metrics}
            )
            for r in baselines[:baseline_runs]
        ],
        curves=_curves(faulted),
    )


def _finite_or_none(values: list[float]) -> list[float | None]:
    return [v if math.isfinite(v) else None for v in values]


def _curves(faulted: list[Row[Any]]) -> list[SensitivityCurveOut]:
    """The core's sensitivity curves over the judged fault runs (the rows hold what the curves read: the
    metrics' indexed copies, which `set_assessment` takes from the metrics as they are)."""
    rows = [
        {
            "fault": r.fault or {},
            "phase": r.phase,
            "outcome": r.outcome,
            "metrics": {m: v for m in CURVE_METRICS if (v := getattr(r, m)) is not None},
        }
        for r in faulted
        if r.outcome is not None and r.fault
    ]
    return [
        SensitivityCurveOut(
            fault=c.fault,
            param=c.param,
            phase=c.phase,
            amplitude=c.amplitude,
            runs=c.n,
            worse_than_nominal=c.worse_than_nominal,
            miss_distance_m=_finite_or_none(c.median.get("miss_distance_m", [])),
        )
        for c in sensitivity_curves(rows)
    ]
