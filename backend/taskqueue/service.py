"""What a worker does with one delivered run: claim it, put it through the run pipeline, store it.

The flight itself is the core's pipeline (`sim_worker.pipeline.run_pipeline`); this module supplies its
steps for the service: `fly` (built-in flight computer, or the worker's bench), live frames and events,
cancellation by the run's status, the baseline from the database, and `store` into the database, which
also advances the campaign (`backend.flows.finish_run`). The claim and the store are a transaction each.

Results travel worker -> database directly (the worker holds a database URL whose role may be limited to
the run tables, see docs/deploy.md); live frames go over Redis (production) or HTTP to the backend (embedded).
"""

import logging
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from sqlalchemy import select
from sqlalchemy.exc import InterfaceError, OperationalError

from backend import flows
from backend.core.config import Settings, get_settings
from backend.core.db import session_scope
from backend.diagnosers import service as diagnoser_service
from backend.live.publisher import LivePublisher
from backend.runs import service as run_service
from backend.runs.models import Run, RunStatus
from backend.taskqueue import bench as bench_host
from sim_worker.diagnosis.model import Diagnoser
from sim_worker.diagnosis.online import OnlineMonitor
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.pipeline import BaselineSource, Fly, RunRecord, run_pipeline
from sim_worker.specs.run import RunSpec

log = logging.getLogger("uavsim.worker")
T = TypeVar("T")

# What a database that is down (restarting, unreachable, refusing connections) raises.
DB_DOWN: tuple[type[Exception], ...] = (OperationalError, InterfaceError)


class DatabaseUnavailable(Exception):
    """The database stayed away longer than `DB_RETRY_S`: the task hands its message back to the broker."""


def with_database(fn: Callable[[], T], *, what: str) -> T:
    """`fn()`, tried again while the database is down (backing off up to 5 s), for at most `DB_RETRY_S`."""
    budget_s = get_settings().DB_RETRY_S
    deadline = time.monotonic() + budget_s
    delay = 0.2
    while True:
        try:
            return fn()
        except DB_DOWN as exc:
            if time.monotonic() + delay > deadline:
                raise DatabaseUnavailable(f"{what}: database unavailable for {budget_s:g} s: {exc}") from exc
            log.warning("%s: database unavailable (%s); retrying in %.1f s", what, type(exc).__name__, delay)
            time.sleep(delay)
            delay = min(5.0, delay * 2)


def _keep_lease(run_id: int, task_id: str, stop: threading.Event, interval_s: float) -> None:
    """Renew the run's lease until `stop`; a failed renewal (the database away) is tried again next time."""
    while not stop.wait(interval_s):
        try:
            with session_scope() as s:
                run_service.refresh_lease(session=s, run_id=run_id, task_id=task_id)
        except Exception as exc:
            log.warning("run %s: lease not renewed: %s", run_id, exc)


def _should_stop(run_id: int) -> Callable[[], bool]:
    """Whether the run was cancelled (or deleted) meanwhile; the engine asks at most every `STOP_POLL_S`."""

    def should_stop() -> bool:
        try:
            with session_scope() as s:
                status = s.scalar(select(Run.status).where(Run.id == run_id))
        except DB_DOWN:
            return False  # the database is away: fly on, the store waits for it to come back
        return status in (RunStatus.cancelled.value, None)

    return should_stop


def _fly(settings: Settings, run_id: int, publisher: LivePublisher, tlog_path: Path) -> Fly:
    """Fly through this worker's bench if it has one, else with the built-in flight computer; live on the side."""
    host = bench_host.current()

    def fly(spec: RunSpec) -> RunResult:
        # events stream as the engine makes them (once, in order); the online detector's `diagnosis` among them
        stop, rate, event = _should_stop(run_id), settings.LIVE_FRAME_RATE_HZ, publisher.event
        if host is None:
            monitor = _online_monitor(spec)
            return run_flight(
                spec,
                on_frame=publisher.send_frame,  # limited before it is built: most frames of a fast run are not
                frame_rate_hz=rate,
                frame_max_wall_hz=publisher.max_rate_hz,
                should_stop=stop,
                on_event=event,
                monitor=monitor,
            )
        # the detector watches the rates the bench flies at
        monitor = _online_monitor(host.bench.run_spec(spec))
        return host.fly(
            spec,
            tlog_path=tlog_path,
            on_frame=publisher.frame,
            frame_rate_hz=rate,
            should_stop=stop,
            on_event=event,
            monitor=monitor,
        )

    return fly


def _baseline(baseline_run_id: int | None) -> BaselineSource | None:
    if baseline_run_id is None:
        return None

    def read() -> RunResult | None:
        with session_scope() as s:
            return run_service.load_result(session=s, run_id=baseline_run_id)

    def load() -> RunResult | None:
        return with_database(read, what=f"baseline run {baseline_run_id}")

    return load


def _current_diagnoser() -> Diagnoser:
    """The default diagnoser at the time the run is analysed (docs/diagnosis.md §7)."""
    with session_scope() as s:
        return diagnoser_service.current_diagnoser(session=s)


def _online_monitor(spec: RunSpec) -> OnlineMonitor | None:
    """The online detector on the diagnoser the run's analysis will use; none when that one cannot be loaded
    (the analysis then says why, and the run flies on: docs/diagnosis.md §7)."""
    try:
        return OnlineMonitor(spec=spec, diagnoser=_current_diagnoser())
    except Exception as exc:
        log.warning("run %s: no online detector: %s", spec.id, exc)
        return None


def _claim(run_id: int, task_id: str, worker_name: str) -> flows.Claim:
    with session_scope() as s:
        return flows.claim_run(session=s, run_id=run_id, task_id=task_id, worker_name=worker_name)


def execute_run(*, run_id: int, task_id: str, worker_name: str) -> str:
    """Fly run `run_id` for task `task_id`; idempotent against duplicates and stale deliveries.

    Waits out a database outage of up to `DB_RETRY_S` while claiming and storing; raises
    `DatabaseUnavailable` beyond it, so the task hands the message back instead of losing the run.
    """
    claim = with_database(lambda: _claim(run_id, task_id, worker_name), what=f"claiming run {run_id}")
    if claim.verdict != "go" or claim.spec is None:
        return claim.verdict
    settings = get_settings()
    stop_lease = threading.Event()
    threading.Thread(
        target=_keep_lease,
        args=(run_id, task_id, stop_lease, settings.HEARTBEAT_INTERVAL_S),
        daemon=True,
        name=f"lease-{run_id}",
    ).start()
    try:
        return _fly_and_store(settings, claim, run_id=run_id, task_id=task_id, worker_name=worker_name)
    finally:
        stop_lease.set()


def _fly_and_store(settings: Settings, claim: flows.Claim, *, run_id: int, task_id: str, worker_name: str) -> str:
    assert claim.spec is not None
    publisher = LivePublisher(settings=settings, run_id=run_id, task_id=task_id)
    final: list[str] = []
    unavailable: list[DatabaseUnavailable] = []
    with tempfile.TemporaryDirectory(prefix="uavsim-tlog-") as tmp:
        tlog_path = Path(tmp) / f"run-{run_id}.tlog"

        def write(record: RunRecord, result: RunResult | None, tlog: bytes | None) -> str:
            with session_scope() as s:
                return flows.finish_run(
                    session=s,
                    run_id=run_id,
                    task_id=task_id,
                    worker_name=worker_name,
                    record=record,
                    result=result,
                    tlog=tlog,
                )

        def store(record: RunRecord, result: RunResult | None) -> None:
            tlog = tlog_path.read_bytes() if tlog_path.exists() and tlog_path.stat().st_size else None
            try:
                final.append(with_database(lambda: write(record, result, tlog), what=f"storing run {run_id}"))
            except DatabaseUnavailable as exc:
                unavailable.append(exc)
                raise

        record = run_pipeline(
            claim.spec,
            fly=_fly(settings, run_id, publisher, tlog_path),
            baseline=_baseline(claim.baseline_run_id),
            store=store,
            diagnoser=_current_diagnoser,
        )
    if unavailable:
        publisher.close(RunStatus.failed.value, outcome=None)
        raise unavailable[0]  # the run stays running with a lapsing lease; the redelivery flies it again
    if record.traceback:
        log.error("run %s failed: %s\n%s", run_id, record.error, record.traceback)
    status = final[0] if final else RunStatus.failed.value  # the store itself failed: the reaper takes over
    publisher.close(status, outcome=record.outcome)
    return status
