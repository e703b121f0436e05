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
from collections.abc import Callable
from pathlib import Path

from sqlalchemy import select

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


def _should_stop(run_id: int) -> Callable[[], bool]:
    """Whether the run was cancelled (or deleted) meanwhile; the engine asks at most every `STOP_POLL_S`."""

    def should_stop() -> bool:
        with session_scope() as s:
            status = s.scalar(select(Run.status).where(Run.id == run_id))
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
                spec, on_frame=publisher.frame, frame_rate_hz=rate, should_stop=stop, on_event=event, monitor=monitor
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

    def load() -> RunResult | None:
        with session_scope() as s:
            return run_service.load_result(session=s, run_id=baseline_run_id)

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


def execute_run(*, run_id: int, task_id: str, worker_name: str) -> str:
    """Fly run `run_id` for task `task_id`; idempotent against duplicates and stale deliveries."""
    with session_scope() as s:
        claim = flows.claim_run(session=s, run_id=run_id, task_id=task_id, worker_name=worker_name)
    if claim.verdict != "go" or claim.spec is None:
        return claim.verdict
    settings = get_settings()
    publisher = LivePublisher(settings=settings, run_id=run_id, task_id=task_id)
    final: list[str] = []
    with tempfile.TemporaryDirectory(prefix="uavsim-tlog-") as tmp:
        tlog_path = Path(tmp) / f"run-{run_id}.tlog"

        def store(record: RunRecord, result: RunResult | None) -> None:
            tlog = tlog_path.read_bytes() if tlog_path.exists() and tlog_path.stat().st_size else None
            with session_scope() as s:
                final.append(
                    flows.finish_run(
                        session=s,
                        run_id=run_id,
                        task_id=task_id,
                        worker_name=worker_name,
                        record=record,
                        result=result,
                        tlog=tlog,
                    )
                )

        record = run_pipeline(
            claim.spec,
            fly=_fly(settings, run_id, publisher, tlog_path),
            baseline=_baseline(claim.baseline_run_id),
            store=store,
            diagnoser=_current_diagnoser,
        )
    if record.traceback:
        log.error("run %s failed: %s\n%s", run_id, record.error, record.traceback)
    status = final[0] if final else RunStatus.failed.value  # the store itself failed: the reaper takes over
    publisher.close(status, outcome=record.outcome)
    return status
