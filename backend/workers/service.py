"""Worker registration, heartbeat, and the reaper that recovers runs of lost workers."""

import logging
from datetime import timedelta
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.campaigns import service as campaign_service
from backend.campaigns.models import Campaign
from backend.core.config import get_settings
from backend.core.db import utcnow
from backend.runs import service as run_service
from backend.runs.models import Run, RunStatus
from backend.workers.models import Worker

log = logging.getLogger("uavsim.reaper")


def queue_for(*, kind: str, bench: str | None) -> str:
    """The queue a worker consumes: `sitl` or `hil.<bench>`."""
    return f"hil.{bench}" if kind == "hil" else "sitl"


def register(
    *,
    session: Session,
    name: str,
    kind: str,
    bench: str | None,
    hostname: str,
    pid: int,
    concurrency: int,
    link: dict[str, Any] | None = None,
) -> Worker:
    """Create or refresh the row of a starting worker (`link`: a bench's protocol, endpoint, state, MAVLink out)."""
    w = session.scalar(select(Worker).where(Worker.name == name))
    if w is None:
        w = Worker(name=name)
        session.add(w)
    w.kind, w.bench, w.queue = kind, bench, queue_for(kind=kind, bench=bench)
    link = link or {}
    w.protocol, w.endpoint = link.get("protocol"), link.get("endpoint")
    w.link_state, w.mavlink_out = link.get("link_state"), link.get("mavlink_out")
    w.hostname, w.pid, w.concurrency = hostname, pid, concurrency
    w.status, w.current_run_id = "idle", None
    w.started_at = w.last_heartbeat = utcnow()
    session.flush()
    return w


def heartbeat(*, session: Session, name: str, link_state: str | None = None) -> None:
    """Refresh a worker's heartbeat (and a bench worker's link state)."""
    w = session.scalar(select(Worker).where(Worker.name == name))
    if w is not None:
        w.last_heartbeat = utcnow()
        if link_state is not None:
            w.link_state = link_state
        if w.status == "offline":
            w.status = "idle"


def set_current(*, session: Session, name: str, run_id: int | None) -> None:
    """Record which run a worker is flying (None: idle)."""
    w = session.scalar(select(Worker).where(Worker.name == name))
    if w is not None:
        w.current_run_id = run_id
        w.status = "busy" if run_id is not None else "idle"
        w.last_heartbeat = utcnow()


def mark_offline(*, session: Session, name: str) -> None:
    """A worker shutting down cleanly."""
    w = session.scalar(select(Worker).where(Worker.name == name))
    if w is not None:
        w.status, w.current_run_id = "offline", None


def bench_served(*, session: Session, bench: str) -> bool:
    """A live worker consumes `hil.<bench>`."""
    return any(is_alive(w) for w in session.scalars(select(Worker).where(Worker.queue == f"hil.{bench}")))


def bench_protocol(*, session: Session, bench: str) -> str | None:
    """The link protocol of a live worker serving `bench` (None when none is registered with one)."""
    for w in session.scalars(select(Worker).where(Worker.queue == f"hil.{bench}")):
        if is_alive(w) and w.protocol:
            return str(w.protocol)
    return None


def is_alive(worker: Worker) -> bool:
    """Heartbeat recent enough."""
    return (
        worker.status != "offline"
        and (utcnow() - worker.last_heartbeat).total_seconds() < get_settings().WORKER_STALE_AFTER_S
    )


def list_workers(*, session: Session) -> list[Worker]:
    """Every registered worker."""
    return list(session.scalars(select(Worker).order_by(Worker.id)))


def reap(*, session: Session) -> list[int]:
    """Recover runs whose worker went silent or that overran the time limit: retry, or fail with a reason.

    Returns the ids of runs acted on.
    """
    settings = get_settings()
    now = utcnow()
    stale_before = now - timedelta(seconds=settings.WORKER_STALE_AFTER_S)
    workers = {w.name: w for w in session.scalars(select(Worker))}
    for wk in workers.values():
        if wk.status != "offline" and wk.last_heartbeat < stale_before:
            wk.status = "offline"
    acted: list[int] = []
    running = list(session.scalars(select(Run).where(Run.status == RunStatus.running.value)))
    for run in running:
        w: Worker | None = workers.get(run.worker_name or "")
        reason = None
        if w is None or w.last_heartbeat < stale_before:
            reason = f"worker {run.worker_name} lost (no heartbeat for {settings.WORKER_STALE_AFTER_S:g} s)"
        elif run.started_at and (now - run.started_at).total_seconds() > settings.RUN_TIME_LIMIT_S + 60:
            reason = f"run exceeded the time limit of {settings.RUN_TIME_LIMIT_S} s"
        elif w.current_run_id not in (None, run.id) and w.concurrency <= 1:
            reason = f"worker {w.name} moved on to run {w.current_run_id}"
        if reason is None:
            continue
        acted.append(run.id)
        campaign = session.get(Campaign, run.campaign_id)
        if run.attempt < settings.MAX_RUN_ATTEMPTS and campaign is not None:
            log.warning("run %s: %s; retrying (attempt %s)", run.id, reason, run.attempt + 1)
            run_service.add_event(session=session, run_id=run.id, t_s=0.0, kind="retry", name="requeued", reason=reason)
            campaign_service.enqueue_runs(session=session, runs=[run], queue=campaign.queue)
        else:
            log.warning("run %s: %s; marking failed", run.id, reason)
            fail_run(session=session, run=run, reason=reason)
            session.commit()
            if run.is_baseline:
                campaign_service.enqueue_dependents(session=session, baseline=run)
            campaign_service.refresh_status(session=session, campaign_id=run.campaign_id)
            session.commit()
    session.commit()
    return acted


def fail_run(*, session: Session, run: Run, reason: str) -> None:
    """Mark a run failed with `reason` (outcome `error`)."""
    run.status = RunStatus.failed.value
    run.error = reason
    run.outcome = "error"
    run.finished_at = utcnow()
    run_service.add_event(session=session, run_id=run.id, t_s=0.0, kind="error", name="failed", reason=reason)
