"""Orchestration: the flows that span domains (campaigns, runs, workers) and the task queue.

Domain services (`backend/<domain>/service.py`) read and write their own tables and nothing else; the
flows here combine them and talk to the task queue. No flow commits: the scope that opened the session
(the request, the worker's task, the reaper's sweep) owns the transaction, and messages go out only once
it has committed (`backend.core.db.after_commit`), so a worker never receives a run whose queued state it
cannot see yet. A sweep that reconciles the queue with the database belongs here too, beside `reap`.
(The layout follows Netflix Dispatch, whose multi-domain flows live in `flows.py`.)
"""

import logging
import uuid
from dataclasses import dataclass
from datetime import timedelta
from typing import Literal

from sqlalchemy.orm import Session

from backend.auth.models import User
from backend.campaigns import service as campaign_service
from backend.campaigns.models import FINAL_CAMPAIGN, Campaign, CampaignStatus
from backend.core.config import get_settings
from backend.core.db import after_commit, utcnow
from backend.core.errors import BadRequest, Conflict, NotFound
from backend.diagnosers import service as diagnoser_service
from backend.diagnosers.models import DiagnoserRow
from backend.diagnosers.schemas import MAX_TRAINING_RUNS
from backend.health import service as health_service
from backend.health.schemas import Readiness
from backend.runs import service as run_service
from backend.runs.models import FINAL_RUN, Run, RunStatus
from backend.taskqueue import dispatch
from backend.taskqueue.celery_app import EVALUATE_TASK_NAME, TRAIN_TASK_NAME
from backend.workers import service as worker_service
from sim_worker.campaign.expand import expand_campaign
from sim_worker.engine.result import RunResult
from sim_worker.faults.catalog import link_refusal
from sim_worker.pipeline import RunRecord
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.results import EventKind
from sim_worker.specs.run import RunSpec

log = logging.getLogger("uavsim.flows")
DIAGNOSER_QUEUE = "sitl"  # diagnoser jobs run on the software workers (a bench worker keeps to its bench)

# ------------------------------------------------------------------------------------------------ campaigns


def campaign_queue(*, session: Session, spec: CampaignSpec, queue: str, check_served: bool = True) -> str:
    """The queue of a campaign: `hil.<bench>` when its spec names a bench (refused when no live worker
    serves that bench, or when `queue` names another one), else `queue`."""
    bench = spec.bench
    if bench is None:
        return queue
    if queue not in ("sitl", f"hil.{bench}"):
        raise BadRequest("bench", f"the spec names bench {bench!r} (queue hil.{bench}) but queue {queue} was asked")
    if check_served and not worker_service.bench_served(session=session, bench=bench):
        hint = "start one: uavsim worker --bench BENCH.yaml"
        raise BadRequest("bench", f"no live worker serves bench {bench!r} ({hint})")
    return f"hil.{bench}"


def refuse_unreachable_faults(*, session: Session, spec: CampaignSpec) -> None:
    """422 naming `faults[i]` when a fault cannot act through the link of the bench the campaign names."""
    protocol = worker_service.bench_protocol(session=session, bench=spec.bench or "")
    if protocol is None:
        return
    for planned in expand_campaign(spec):
        for f in planned.run.faults:
            why = link_refusal(f, protocol)
            if why is None:
                continue
            index = next((i for i, cf in enumerate(spec.faults) if f.id == cf.id or f.id in (cf.random_of or [])), 0)
            raise BadRequest(f"faults[{index}]", f"bench {spec.bench} ({protocol}): {why}")


def create_campaign(
    *, session: Session, data: object, queue: str, user: User | None, start: bool = False, check_bench: bool = True
) -> Campaign:
    """Validate a spec, store it expanded into runs (a draft), and start it if asked."""
    spec = campaign_service.validate_spec(data=data)
    queue = campaign_queue(session=session, spec=spec, queue=queue, check_served=check_bench)
    if check_bench and spec.bench is not None:
        refuse_unreachable_faults(session=session, spec=spec)
    campaign = campaign_service.create_campaign(session=session, spec=spec, queue=queue, user=user)
    if start:
        start_campaign(session=session, campaign=campaign)
    return campaign


def clone_campaign(*, session: Session, campaign: Campaign, user: User | None) -> Campaign:
    """A new draft campaign from the same spec."""
    clone = create_campaign(session=session, data=campaign.spec, queue=campaign.queue, user=user, check_bench=False)
    clone.cloned_from_id = campaign.id
    return clone


def start_campaign(*, session: Session, campaign: Campaign) -> Campaign:
    """Queue a draft campaign: baselines (and runs without one) now, fault runs once their baseline ends."""
    campaign_service.mark_queued(campaign=campaign)
    first = run_service.first_runs(session=session, campaign_id=campaign.id)
    enqueue_runs(session=session, runs=first, queue=campaign.queue)
    if not first:
        refresh_status(session=session, campaign_id=campaign.id)
    return campaign


def cancel_campaign(*, session: Session, campaign: Campaign, reason: str) -> Campaign:
    """Cancel a campaign: its pending, queued and running runs are cancelled and their tasks revoked."""
    campaign_service.mark_cancelled(campaign=campaign, reason=reason)
    live = run_service.runs_of(
        session=session, campaign_id=campaign.id, statuses=[RunStatus.pending, RunStatus.queued, RunStatus.running]
    )
    task_ids = [r.task_id for r in live if r.task_id]
    now = campaign.finished_at or utcnow()
    for run in live:
        run_service.mark_cancelled(session=session, run=run, reason=reason, now=now)
    after_commit(session, lambda: dispatch.revoke(task_ids))
    return campaign


def refresh_status(*, session: Session, campaign_id: int) -> Campaign | None:
    """Derive the campaign's status from its runs (its row locked on PostgreSQL while doing so)."""
    campaign = campaign_service.find_campaign(session=session, campaign_id=campaign_id, for_update=True)
    if campaign is not None:
        campaign_service.derive_status(session=session, campaign=campaign)
    return campaign


# ------------------------------------------------------------------------------------------------ runs


def _send_all(messages: list[dispatch.RunMessage]) -> None:
    for i, msg in enumerate(messages):
        try:
            dispatch.dispatch(msg)
        except dispatch.BROKER_ERRORS as exc:
            # the runs are queued in the database, the source of truth: `reconcile` sends them once the
            # broker is back; trying the others now would only wait out the same outage again
            log.warning("broker unreachable (%s); %s run(s) left to reconciliation", exc, len(messages) - i)
            return


def enqueue_runs(*, session: Session, runs: list[Run], queue: str) -> int:
    """Mark runs queued with a fresh task id; they are sent once the transaction commits. How many were queued."""
    messages = []
    for run in runs:
        task_id = run_service.mark_queued(session=session, run=run)
        if task_id is not None:
            messages.append(dispatch.RunMessage(run_id=run.id, task_id=task_id, queue=queue))

    if messages:
        after_commit(session, lambda: _send_all(messages))
    return len(messages)


def enqueue_dependents(*, session: Session, baseline: Run) -> int:
    """Queue the fault runs waiting on `baseline` (unless their campaign has ended)."""
    campaign = session.get(Campaign, baseline.campaign_id)
    if campaign is None or campaign.status in FINAL_CAMPAIGN:
        return 0
    waiting = run_service.dependents_of(session=session, baseline_id=baseline.id)
    return enqueue_runs(session=session, runs=waiting, queue=campaign.queue)


def after_run(*, session: Session, run: Run) -> None:
    """A run has ended: queue the fault runs waiting on it, update its campaign's status."""
    if run.is_baseline:
        enqueue_dependents(session=session, baseline=run)
    refresh_status(session=session, campaign_id=run.campaign_id)


def fail_run(*, session: Session, run: Run, reason: str) -> None:
    """Fail a run with `reason` (outcome `error`) and advance its campaign."""
    run_service.mark_failed(session=session, run=run, reason=reason)
    after_run(session=session, run=run)


Verdict = Literal["go", "missing", "stale", "done", "duplicate", "failed"]


@dataclass(frozen=True)
class Claim:
    """What a worker may do with a delivered run: `go` (with its spec and baseline) or why not."""

    verdict: Verdict
    spec: RunSpec | None = None
    baseline_run_id: int | None = None


def claim_run(*, session: Session, run_id: int, task_id: str, worker_name: str) -> Claim:
    """A worker takes run `run_id` for task `task_id`; duplicates, stale and redelivered tasks are sorted out.

    Idempotent: a message for a run already finished (`done`), re-sent under another task id (`stale`), or
    claimed by a process whose lease is fresh (`duplicate`) is dropped; only a run left `running` by a dead
    process is taken over (a new attempt, bounded by MAX_RUN_ATTEMPTS)."""
    run = session.get(Run, run_id)
    if run is None:
        return Claim("missing")
    if run.task_id != task_id:
        return Claim("stale")  # superseded by a retry, or a message from another deployment
    if run.status in FINAL_RUN:
        return Claim("done")
    if run.status == RunStatus.running.value:
        settings = get_settings()
        if run_service.lease_is_fresh(run=run, now=utcnow(), stale_after_s=settings.WORKER_STALE_AFTER_S):
            return Claim("duplicate")  # a live process is flying it: this is a second copy of its message
        # redelivered: the process that had it died
        reason = f"redelivered after worker {run.worker_name} was lost"
        if run.attempt >= settings.MAX_RUN_ATTEMPTS:
            fail_run(session=session, run=run, reason=f"{reason}; gave up after {run.attempt} attempts")
            return Claim("failed")
        run.attempt += 1
        run_service.add_event(
            session=session, run_id=run.id, t_s=0.0, kind=EventKind.retry, name="redelivered", reason=reason
        )
    run_service.mark_running(run=run, worker_name=worker_name)
    worker_service.set_current(session=session, name=worker_name, run_id=run.id)
    campaign = session.get(Campaign, run.campaign_id)
    if campaign is not None and campaign.status == CampaignStatus.queued.value:
        campaign.status = CampaignStatus.running.value
    return Claim("go", RunSpec.model_validate(run.spec), run.baseline_run_id)


def finish_run(
    *,
    session: Session,
    run_id: int,
    task_id: str,
    worker_name: str,
    record: RunRecord,
    result: RunResult | None,
    tlog: bytes | None,
) -> str:
    """Store what the pipeline produced for a claimed run, free its worker, advance its campaign.

    Returns the run's final status, or `superseded` when the run was meanwhile given to another task.
    """
    run = session.get(Run, run_id)
    if run is None or run.task_id != task_id:
        return "superseded"
    if result is not None:
        run_service.store_result(session=session, run=run, result=result)
        flown = record.spec.model_dump(mode="json")
        if flown != run.spec:
            run.spec = flown  # as the bench flew it (its execution settings)
    if tlog is not None:
        run_service.store_tlog(session=session, run=run, data=tlog)
    if run.status == RunStatus.cancelled.value:
        status = RunStatus.cancelled
    else:
        status = RunStatus.failed if record.error else RunStatus.completed
        run.status = status.value
        run.error = record.error if not record.traceback else f"{record.error}\n{record.traceback}"
        if record.outcome is not None:
            run_service.set_assessment(run=run, outcome=record.outcome, metrics=record.metrics)
            run_service.set_analysis(run=run, analysis=record.analysis)
        run.finished_at = utcnow()
    run.wall_time_s = record.wall_time_s
    worker_service.set_current(session=session, name=worker_name, run_id=None)
    after_run(session=session, run=run)
    return status.value


def reap(*, session: Session) -> list[int]:
    """Recover runs whose worker went silent or that overran the time limit: retry, or fail with a reason.

    Returns the ids of the runs acted on.
    """
    settings = get_settings()
    acted: list[int] = []
    for run, reason in worker_service.stalled_runs(session=session, now=utcnow()):
        acted.append(run.id)
        campaign = session.get(Campaign, run.campaign_id)
        if run.attempt < settings.MAX_RUN_ATTEMPTS and campaign is not None:
            log.warning("run %s: %s; retrying (attempt %s)", run.id, reason, run.attempt + 1)
            run_service.add_event(
                session=session, run_id=run.id, t_s=0.0, kind=EventKind.retry, name="requeued", reason=reason
            )
            enqueue_runs(session=session, runs=[run], queue=campaign.queue)
        else:
            log.warning("run %s: %s; marking failed", run.id, reason)
            fail_run(session=session, run=run, reason=reason)
    return acted


def reconcile(*, session: Session) -> list[int]:
    """Send again the queued runs whose message is lost, or fail them with the reason after MAX_RUN_RESENDS.

    The database is the source of truth (docs/deploy.md "Outages"): a run queued for RESEND_AFTER_S that no
    worker has claimed, whose task id is not waiting in the broker nor held by a live worker (where the
    broker lets us ask), lost its message (never sent while the broker was down, dropped by a broker
    restarted without persistence, or delivered to a worker that died before claiming it). It gets a fresh
    task id, so a late copy of the old message is `stale`. Raises one of `dispatch.BROKER_ERRORS` when the
    broker cannot be listed (nothing is changed then). Returns the ids of the runs acted on.
    """
    settings = get_settings()
    now = utcnow()
    candidates = run_service.unclaimed_runs(
        session=session, queued_before=now - timedelta(seconds=settings.RESEND_AFTER_S)
    )
    if not candidates:
        return []
    queues = {}
    for run in candidates:
        campaign = session.get(Campaign, run.campaign_id)
        queues[run.id] = campaign.queue if campaign is not None else "sitl"
    waiting = dispatch.waiting_task_ids(set(queues.values()))
    lost = [r for r in candidates if r.task_id not in waiting]
    # a live worker may hold a delivered message it has not started (e.g. prefetched again after it
    # reconnected to the broker while flying another run): asked where the broker can broadcast
    held = dispatch.held_task_ids([str(r.task_id) for r in lost]) if lost else set()
    if held:
        lost = [r for r in lost if r.task_id not in held]
    resent = run_service.resend_counts(session=session, run_ids=[r.id for r in lost])
    acted: list[int] = []
    messages: list[dispatch.RunMessage] = []
    for run in lost:
        age_s = (now - run.queued_at).total_seconds() if run.queued_at else 0.0
        reason = f"its message was lost: queued {age_s:.0f} s ago, not claimed, not waiting in {queues[run.id]}"
        n = resent.get(run.id, 0)
        if n >= settings.MAX_RUN_RESENDS:
            log.warning("run %s: %s; marking failed after %s re-sends", run.id, reason, n)
            fail_run(session=session, run=run, reason=f"{reason}; gave up after {n} re-sends")
            acted.append(run.id)
            continue
        task_id = run_service.mark_resent(session=session, run=run, reason=reason)
        if task_id is None:
            continue  # claimed (or cancelled) meanwhile
        log.warning("run %s: %s; sending it again", run.id, reason)
        messages.append(dispatch.RunMessage(run_id=run.id, task_id=task_id, queue=queues[run.id]))
        acted.append(run.id)
    if messages:
        after_commit(session, lambda: _send_all(messages))
    return acted


def readiness() -> Readiness:
    """Whether the platform can take work: the database and the broker, each checked on its own."""
    database = health_service.check(probe=health_service.ping_database)
    broker = health_service.check(probe=dispatch.broker_reachable)
    ready = database.ok and broker.ok
    return Readiness(status="ready" if ready else "unavailable", database=database, broker=broker)


# ------------------------------------------------------------------------------------------------ diagnosers


def _job_campaign(*, session: Session, campaign_id: int, field: str, need_baseline: bool) -> tuple[int, int]:
    """A finished campaign with completed fault runs (and baselines, if asked), else a 4xx naming `field`;
    its completed (baselines, fault runs)."""
    campaign = session.get(Campaign, campaign_id)
    if campaign is None:
        raise NotFound("campaign", campaign_id, field=field)
    if campaign.status not in FINAL_CAMPAIGN:
        raise Conflict(f"campaign {campaign_id} is {campaign.status}: it has not finished", field=field)
    baselines, faults = run_service.completed_counts(session=session, campaign_id=campaign_id)
    if faults == 0:
        raise BadRequest(field, f"campaign {campaign_id} has no completed fault runs")
    if need_baseline and baselines == 0:
        raise BadRequest(field, f"campaign {campaign_id} has no completed baselines")
    return baselines, faults


def train_diagnoser(*, session: Session, name: str, campaign_ids: list[int], user: User | None) -> DiagnoserRow:
    """Check the campaigns, create the diagnoser and queue its training (sent once committed)."""
    total = 0
    baselines = 0
    for i, cid in enumerate(campaign_ids):
        b, f = _job_campaign(session=session, campaign_id=cid, field=f"campaign_ids[{i}]", need_baseline=False)
        baselines += b
        total += b + f
    if baselines == 0:
        raise BadRequest("campaign_ids", "no completed baseline to calibrate on in these campaigns")
    if total > MAX_TRAINING_RUNS:
        raise BadRequest("campaign_ids", f"{total} completed runs: a training takes at most {MAX_TRAINING_RUNS}")
    row = diagnoser_service.create_diagnoser(session=session, name=name, campaign_ids=campaign_ids, user=user)
    row.task_id = uuid.uuid4().hex
    msg = dispatch.JobMessage(
        task=TRAIN_TASK_NAME, task_id=row.task_id, queue=DIAGNOSER_QUEUE, kwargs={"diagnoser_id": row.id}
    )
    after_commit(session, lambda: dispatch.dispatch(msg))
    return row


def evaluate_diagnoser(*, session: Session, row: DiagnoserRow, campaign_id: int) -> DiagnoserRow:
    """Check the campaign and queue the diagnoser's evaluation on it (sent once committed)."""
    _, faults = _job_campaign(session=session, campaign_id=campaign_id, field="campaign_id", need_baseline=True)
    if faults > MAX_TRAINING_RUNS:
        raise BadRequest("campaign_id", f"{faults} fault runs: an evaluation takes at most {MAX_TRAINING_RUNS}")
    task_id = uuid.uuid4().hex
    diagnoser_service.start_evaluation(session=session, row=row, campaign_id=campaign_id, task_id=task_id)
    msg = dispatch.JobMessage(
        task=EVALUATE_TASK_NAME, task_id=task_id, queue=DIAGNOSER_QUEUE, kwargs={"diagnoser_id": row.id}
    )
    after_commit(session, lambda: dispatch.dispatch(msg))
    return row
