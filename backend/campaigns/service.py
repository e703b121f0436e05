"""Campaigns: create from a spec, expand into runs, start/cancel/clone/delete, progress, report."""

import uuid
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from backend.auth.models import User
from backend.campaigns.models import FINAL_CAMPAIGN, Campaign, CampaignStatus
from backend.core.config import get_settings
from backend.core.db import utcnow
from backend.core.errors import BadRequest, Conflict, NotFound
from backend.runs import service as run_service
from backend.runs.models import FINAL_RUN, Run, RunStatus
from backend.worker import dispatch


def _spec_error(exc: Exception) -> BadRequest:
    field = str(getattr(exc, "field", "") or "")
    message = str(getattr(exc, "message", "") or exc)
    return BadRequest(field or "body", message)


def validate_spec(*, data: Any) -> Any:
    """Validate a campaign spec (plain JSON data) against the contract, the run-count limit
    (UAVSIM_MAX_CAMPAIGN_RUNS, counted before anything is expanded) and the fault catalog."""
    from sim_worker.campaign.load import SpecError, campaign_from_data

    try:
        return campaign_from_data(data, max_runs=get_settings().MAX_CAMPAIGN_RUNS)
    except SpecError as exc:
        raise _spec_error(exc) from None


def bench_queue(*, session: Session, spec: Any, queue: str, check_served: bool = True) -> str:
    """The queue of a campaign: `hil.<bench>` when its spec names a bench (refused when no live worker
    serves that bench, or when `queue` names another one), else `queue`."""
    bench = getattr(spec, "bench", None)
    if bench is None:
        return queue
    if queue not in ("sitl", f"hil.{bench}"):
        raise BadRequest("bench", f"the spec names bench {bench!r} (queue hil.{bench}) but queue {queue} was asked")
    if check_served:
        from backend.workers.service import bench_served

        if not bench_served(session=session, bench=bench):
            raise BadRequest(
                "bench", f"no live worker serves bench {bench!r} (start one: uavsim worker --bench BENCH.yaml)"
            )
    return f"hil.{bench}"


def refuse_unreachable_faults(*, session: Session, spec: Any, planned: list[Any]) -> None:
    """422 naming `faults[i]` when a fault cannot act through the link of the bench the campaign names."""
    from backend.workers.service import bench_protocol
    from sim_worker.faults.catalog import link_refusal

    protocol = bench_protocol(session=session, bench=spec.bench)
    if protocol is None:
        return
    for p in planned:
        for f in p.run.faults:
            why = link_refusal(f, protocol)
            if why is None:
                continue
            index = next(
                (i for i, cf in enumerate(spec.faults) if f.id == cf.id or f.id in (cf.random_of or [])), 0
            )
            raise BadRequest(f"faults[{index}]", f"bench {spec.bench} ({protocol}): {why}")


def create_campaign(
    *, session: Session, data: Any, queue: str = "sitl", user: User | None = None, check_bench: bool = True
) -> Campaign:
    """Validate `data`, expand it into runs and store both (status draft)."""
    from sim_worker.campaign.expand import expand_campaign
    from sim_worker.campaign.load import SpecError

    spec = validate_spec(data=data)
    queue = bench_queue(session=session, spec=spec, queue=queue, check_served=check_bench)
    try:
        planned = expand_campaign(spec)
    except SpecError as exc:
        raise _spec_error(exc) from None
    if check_bench and getattr(spec, "bench", None) is not None:
        refuse_unreachable_faults(session=session, spec=spec, planned=planned)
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


def get_campaign(*, session: Session, campaign_id: int) -> Campaign:
    """The campaign `campaign_id`, else 404."""
    campaign = session.get(Campaign, campaign_id)
    if campaign is None:
        raise NotFound("campaign", campaign_id)
    return campaign


def progress(*, session: Session, campaign_id: int) -> dict[str, Any]:
    """Run counts by status and by outcome."""
    out: dict[str, Any] = {s.value: 0 for s in RunStatus}
    for status, n in session.execute(
        select(Run.status, func.count()).where(Run.campaign_id == campaign_id).group_by(Run.status)
    ):
        out[status] = int(n)
    out["total"] = sum(out[s.value] for s in RunStatus)
    out["done"] = sum(out[s.value] for s in FINAL_RUN)
    out["outcomes"] = {
        str(o): int(n)
        for o, n in session.execute(
            select(Run.outcome, func.count())
            .where(Run.campaign_id == campaign_id, Run.outcome.is_not(None))
            .group_by(Run.outcome)
        )
    }
    return out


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


def enqueue_runs(*, session: Session, runs: list[Run], queue: str) -> int:
    """Mark runs queued with a fresh task id, commit, then send them; returns how many were sent."""
    messages = []
    for run in runs:
        task_id = uuid.uuid4().hex
        res = session.execute(
            update(Run)
            .where(Run.id == run.id, Run.status.in_([RunStatus.pending.value, RunStatus.running.value]))
            .values(status=RunStatus.queued.value, task_id=task_id, queued_at=utcnow(), attempt=Run.attempt + 1)
        )
        if getattr(res, "rowcount", 1):
            messages.append(dispatch.RunMessage(run_id=run.id, task_id=task_id, queue=queue))
    session.commit()
    for msg in messages:
        dispatch.dispatch(msg)
    return len(messages)


def start_campaign(*, session: Session, campaign: Campaign) -> Campaign:
    """Queue a draft campaign: baselines (and runs without one) now, fault runs once their baseline ends."""
    if campaign.status != CampaignStatus.draft.value:
        raise Conflict(f"campaign {campaign.id} is {campaign.status}; only a draft can be started")
    campaign.status = CampaignStatus.queued.value
    campaign.started_at = utcnow()
    first = list(
        session.scalars(
            select(Run).where(
                Run.campaign_id == campaign.id,
                Run.status == RunStatus.pending.value,
                Run.baseline_run_id.is_(None),
            )
        )
    )
    enqueue_runs(session=session, runs=first, queue=campaign.queue)
    if not first:
        refresh_status(session=session, campaign_id=campaign.id)
        session.commit()
    return campaign


def enqueue_dependents(*, session: Session, baseline: Run) -> int:
    """Queue the fault runs waiting on `baseline` (unless their campaign is cancelled)."""
    campaign = session.get(Campaign, baseline.campaign_id)
    if campaign is None or campaign.status in FINAL_CAMPAIGN:
        return 0
    waiting = list(
        session.scalars(select(Run).where(Run.baseline_run_id == baseline.id, Run.status == RunStatus.pending.value))
    )
    return enqueue_runs(session=session, runs=waiting, queue=campaign.queue)


def refresh_status(*, session: Session, campaign_id: int) -> Campaign | None:
    """Derive the campaign status from its runs (running, completed, failed) unless cancelled."""
    stmt = select(Campaign).where(Campaign.id == campaign_id)
    if session.get_bind().dialect.name == "postgresql":
        stmt = stmt.with_for_update()
    campaign = session.scalar(stmt)
    if campaign is None or campaign.status in (CampaignStatus.draft.value, CampaignStatus.cancelled.value):
        return campaign
    p = progress(session=session, campaign_id=campaign_id)
    if p["total"] and p["done"] == p["total"]:
        campaign.status = (CampaignStatus.failed if p["failed"] else CampaignStatus.completed).value
        campaign.finished_at = campaign.finished_at or utcnow()
    elif p["running"] or p["done"]:
        campaign.status = CampaignStatus.running.value
    return campaign


def cancel_campaign(*, session: Session, campaign: Campaign, reason: str) -> Campaign:
    """Cancel a campaign: its pending, queued and running runs are cancelled and their tasks revoked."""
    if campaign.status in FINAL_CAMPAIGN:
        raise Conflict(f"campaign {campaign.id} is already {campaign.status}")
    now = utcnow()
    campaign.status = CampaignStatus.cancelled.value
    campaign.cancel_reason = reason
    campaign.finished_at = now
    live = list(
        session.scalars(
            select(Run).where(
                Run.campaign_id == campaign.id,
                Run.status.in_([RunStatus.pending.value, RunStatus.queued.value, RunStatus.running.value]),
            )
        )
    )
    task_ids = [r.task_id for r in live if r.task_id]
    for run in live:
        was = run.status
        run.status = RunStatus.cancelled.value
        run.finished_at = now
        run.error = f"cancelled: {reason}"
        run_service.add_event(session=session, run_id=run.id, t_s=0.0, kind="cancel", name=was, reason=reason)
    session.commit()
    dispatch.revoke(task_ids)
    return campaign


def clone_campaign(*, session: Session, campaign: Campaign, user: User | None) -> Campaign:
    """A new draft campaign from the same spec."""
    clone = create_campaign(session=session, data=campaign.spec, queue=campaign.queue, user=user, check_bench=False)
    clone.cloned_from_id = campaign.id
    return clone


def delete_campaign(*, session: Session, campaign: Campaign) -> None:
    """Delete a campaign that is not queued or running, with its runs and data."""
    if campaign.status in (CampaignStatus.queued.value, CampaignStatus.running.value):
        raise Conflict(f"campaign {campaign.id} is {campaign.status}; cancel it before deleting")
    session.delete(campaign)


_REPORT_METRICS = (
    "miss_distance_m",
    "altitude_lost_m",
    "distance_after_fault_m",
    "peak_roll_dev_rad",
    "peak_pitch_dev_rad",
    "peak_rate_radps",
    "detection_time_s",
    "mode_changes",
)
_SEVERITY = ["nominal", "degraded", "mission_failed", "lost_control", "error"]


def campaign_report(*, session: Session, campaign: Campaign) -> dict[str, Any]:
    """The matrix fault x phase -> outcome (worst over repetitions/magnitudes) with the figures per cell."""
    runs = list(session.scalars(select(Run).where(Run.campaign_id == campaign.id).order_by(Run.id)))
    cells: dict[str, dict[str, dict[str, Any]]] = {}
    baselines = []
    for r in runs:
        if r.is_baseline:
            baselines.append(
                {"run_id": r.id, "key": r.key, "status": r.status, "outcome": r.outcome, "metrics": r.metrics}
            )
            continue
        fid = r.fault_id or "?"
        phase = r.phase or "-"
        cell = cells.setdefault(fid, {}).setdefault(phase, {"outcome": None, "outcomes": {}, "runs": [], "figures": {}})
        cell["runs"].append(
            {
                "run_id": r.id,
                "status": r.status,
                "outcome": r.outcome,
                "params": (r.fault or {}).get("params"),
            }
        )
        if r.outcome:
            cell["outcomes"][r.outcome] = cell["outcomes"].get(r.outcome, 0) + 1
            worst = cell["outcome"]
            if worst is None or _SEVERITY.index(r.outcome) > _SEVERITY.index(worst):
                cell["outcome"] = r.outcome
        for m in _REPORT_METRICS:
            v = getattr(r, m)
            if v is not None:
                cell["figures"].setdefault(m, []).append(float(v))
    for by_phase in cells.values():
        for cell in by_phase.values():
            cell["figures"] = {
                m: {"min": min(vs), "max": max(vs), "mean": sum(vs) / len(vs)} for m, vs in cell["figures"].items()
            }
    phases = sorted({p for by_phase in cells.values() for p in by_phase})
    return {
        "campaign_id": campaign.id,
        "name": campaign.name,
        "status": campaign.status,
        "progress": progress(session=session, campaign_id=campaign.id),
        "faults": sorted(cells),
        "phases": phases,
        "matrix": {fid: {ph: c["outcome"] for ph, c in by_phase.items()} for fid, by_phase in cells.items()},
        "cells": cells,
        "baselines": baselines,
    }
