"""Worker registration, heartbeat, liveness, and which running runs have lost their worker. Database work only.

What is done with a run whose worker was lost (retry or fail, then advance its campaign) is `backend.flows.reap`.
"""

from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.core.config import get_settings
from backend.core.db import utcnow
from backend.runs.models import Run, RunStatus
from backend.workers.models import Worker, WorkerStatus


def queue_for(*, kind: str, bench: str | None) -> str:
    """The queue a worker consumes: `sitl` or `hil.<bench>`."""
    return f"hil.{bench}" if kind == "hil" else "sitl"


def _by_name(session: Session, name: str) -> Worker | None:
    return session.scalar(select(Worker).where(Worker.name == name))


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
    w = _by_name(session, name)
    if w is None:
        w = Worker(name=name)
        session.add(w)
    w.kind, w.bench, w.queue = kind, bench, queue_for(kind=kind, bench=bench)
    link = link or {}
    w.protocol, w.endpoint = link.get("protocol"), link.get("endpoint")
    w.link_state, w.mavlink_out = link.get("link_state"), link.get("mavlink_out")
    w.hostname, w.pid, w.concurrency = hostname, pid, concurrency
    w.status, w.current_run_id = WorkerStatus.idle.value, None
    w.started_at = w.last_heartbeat = utcnow()
    session.flush()
    return w


def heartbeat(*, session: Session, name: str, link_state: str | None = None) -> bool:
    """Refresh a worker's heartbeat (and a bench worker's link state); False when it has no row."""
    w = _by_name(session, name)
    if w is None:
        return False
    w.last_heartbeat = utcnow()
    if link_state is not None:
        w.link_state = link_state
    if w.status == WorkerStatus.offline.value:
        w.status = WorkerStatus.idle.value
    return True


def set_current(*, session: Session, name: str, run_id: int | None) -> None:
    """Record which run a worker is flying (None: idle)."""
    w = _by_name(session, name)
    if w is not None:
        w.current_run_id = run_id
        w.status = (WorkerStatus.busy if run_id is not None else WorkerStatus.idle).value
        w.last_heartbeat = utcnow()


def mark_offline(*, session: Session, name: str) -> None:
    """A worker shutting down cleanly."""
    w = _by_name(session, name)
    if w is not None:
        w.status, w.current_run_id = WorkerStatus.offline.value, None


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
        worker.status != WorkerStatus.offline.value
        and (utcnow() - worker.last_heartbeat).total_seconds() < get_settings().WORKER_STALE_AFTER_S
    )


def list_workers(*, session: Session) -> list[Worker]:
    """Every registered worker."""
    return list(session.scalars(select(Worker).order_by(Worker.id)))


def stalled_runs(*, session: Session, now: datetime) -> list[tuple[Run, str]]:
    """Running runs that will not finish by themselves, each with why: their worker went silent, the process
    flying them stopped renewing their lease, they overran the time limit, or their (single-slot) worker moved
    on. Silent workers are marked offline."""
    settings = get_settings()
    stale_before = now - timedelta(seconds=settings.WORKER_STALE_AFTER_S)
    workers = {w.name: w for w in session.scalars(select(Worker))}
    for wk in workers.values():
        if wk.status != WorkerStatus.offline.value and wk.last_heartbeat < stale_before:
            wk.status = WorkerStatus.offline.value
    stalled: list[tuple[Run, str]] = []
    for run in session.scalars(select(Run).where(Run.status == RunStatus.running.value)):
        w = workers.get(run.worker_name or "")
        if w is None or w.last_heartbeat < stale_before:
            reason = f"worker {run.worker_name} lost (no heartbeat for {settings.WORKER_STALE_AFTER_S:g} s)"
        elif run.alive_at is not None and run.alive_at < stale_before:
            # the worker lives on but the process that flew the run does not (a pool process killed, or its
            # task gave up while the database was away)
            quiet = f"{settings.WORKER_STALE_AFTER_S:g} s"
            reason = f"worker {run.worker_name} stopped flying it (lease not renewed for {quiet})"
        elif run.started_at and (now - run.started_at).total_seconds() > settings.RUN_TIME_LIMIT_S + 60:
            reason = f"run exceeded the time limit of {settings.RUN_TIME_LIMIT_S} s"
        elif w.current_run_id not in (None, run.id) and w.concurrency <= 1:
            reason = f"worker {w.name} moved on to run {w.current_run_id}"
        else:
            continue
        stalled.append((run, reason))
    return stalled
