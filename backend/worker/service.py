"""What a worker does with one run: load, fly, assess, store, advance the campaign.

Results travel worker -> database directly (the worker holds a database URL whose role may be limited to
the run tables, see docs/deploy.md); live frames go over Redis (production) or HTTP to the backend (embedded).
"""

import logging
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sqlalchemy import select

from backend.campaigns import service as campaign_service
from backend.campaigns.models import Campaign, CampaignStatus
from backend.core.config import get_settings
from backend.core.db import new_session, session_scope, utcnow
from backend.live.publisher import LivePublisher
from backend.runs import service as run_service
from backend.runs.models import FINAL_RUN, Run, RunStatus
from backend.timeseries import service as ts
from backend.worker import bench as bench_host
from backend.workers import service as worker_service
from backend.workers.service import fail_run
from sim_worker.analysis.integrity import RunRefused
from sim_worker.engine.result import RunResult
from sim_worker.specs.results import Event
from sim_worker.specs.run import RunSpec

log = logging.getLogger("uavsim.worker")
FINAL = {s.value for s in FINAL_RUN}
LINK_LOST = "link_lost"


def load_result(*, run_id: int) -> RunResult | None:
    """A stored run rebuilt as a RunResult (for assessing runs against their baseline)."""
    with new_session() as s:
        run = s.get(Run, run_id)
        if run is None or run.status != RunStatus.completed.value:
            return None
        cols = ts.load_columns(session=s, run_id=run_id)
        events = [
            Event(t_s=e.t_s, kind=e.kind, name=e.name, reason=e.reason, data=e.data)
            for e in run_service.events_of(session=s, run_id=run_id)
            if e.kind not in ("retry", "cancel", "error")
        ]
        t = cols.get("t_s")
        return RunResult(
            spec=RunSpec.model_validate(run.spec),
            columns=cols,
            events=events,
            end_reason=run.end_reason or "",
            end_time_s=float(t[-1]) if t is not None and t.size else 0.0,
            wall_time_s=run.wall_time_s or 0.0,
        )


def _stopper(run_id: int, every_s: float = 1.0) -> Callable[[], bool]:
    """A `should_stop` that polls the run's status at most once per `every_s` of wall time."""
    state = {"next": time.monotonic() + every_s, "stop": False}

    def should_stop() -> bool:
        now = time.monotonic()
        if now >= state["next"]:
            state["next"] = now + every_s
            with new_session() as s:
                status = s.scalar(select(Run.status).where(Run.id == run_id))
            state["stop"] = status in (RunStatus.cancelled.value, None)
        return bool(state["stop"])

    return should_stop


def _begin(*, run_id: int, task_id: str, worker_name: str) -> tuple[str, dict[str, Any] | None]:
    """Claim the run for this task; returns (verdict, run spec) with verdict `go` or why not."""
    settings = get_settings()
    with session_scope() as s:
        run = s.get(Run, run_id)
        if run is None:
            return "missing", None
        if run.task_id != task_id:
            return "stale", None  # superseded by a retry, or a message from another deployment
        if run.status in FINAL:
            return "done", None
        if run.status == RunStatus.running.value:  # redelivered: the worker that had it died
            reason = f"redelivered after worker {run.worker_name} was lost"
            if run.attempt >= settings.MAX_RUN_ATTEMPTS:
                fail_run(session=s, run=run, reason=f"{reason}; gave up after {run.attempt} attempts")
                return "failed", None
            run.attempt += 1
            run_service.add_event(session=s, run_id=run.id, t_s=0.0, kind="retry", name="redelivered", reason=reason)
        run.status = RunStatus.running.value
        run.worker_name = worker_name
        run.started_at = utcnow()
        run.error = None
        worker_service.set_current(session=s, name=worker_name, run_id=run.id)
        campaign = s.get(Campaign, run.campaign_id)
        if campaign is not None and campaign.status == CampaignStatus.queued.value:
            campaign.status = CampaignStatus.running.value
        return "go", dict(run.spec)


def _advance(*, run_id: int) -> None:
    """After a run ends: queue the fault runs waiting on it, update the campaign's status."""
    with session_scope() as s:
        run = s.get(Run, run_id)
        if run is None:
            return
        if run.is_baseline:
            campaign_service.enqueue_dependents(session=s, baseline=run)
        campaign_service.refresh_status(session=s, campaign_id=run.campaign_id)


def execute_run(*, run_id: int, task_id: str, worker_name: str) -> str:
    """Fly run `run_id` for task `task_id`; idempotent against duplicates and stale deliveries."""
    settings = get_settings()
    verdict, raw_spec = _begin(run_id=run_id, task_id=task_id, worker_name=worker_name)
    if verdict == "failed":
        _advance(run_id=run_id)
    if verdict != "go" or raw_spec is None:
        return verdict
    from sim_worker.analysis.assess import assess_run
    from sim_worker.engine.run import run_flight

    spec = RunSpec.model_validate(raw_spec)
    bench = bench_host.current()  # a HIL worker: the run flies through its bench's link
    publisher = LivePublisher(settings=settings, run_id=run_id, task_id=task_id)
    wall0 = time.perf_counter()
    status = RunStatus.completed.value
    error: str | None = None
    outcome: str | None = None
    metrics: dict[str, Any] | None = None
    result: RunResult | None = None
    flown: RunSpec | None = None
    tlog: bytes | None = None
    with tempfile.TemporaryDirectory(prefix="uavsim-tlog-") as tmp:
        tlog_path = Path(tmp) / f"run-{run_id}.tlog"
        try:
            kwargs: dict[str, Any] = {
                "frame_rate_hz": settings.LIVE_FRAME_RATE_HZ,
                "should_stop": _stopper(run_id),
            }
            if bench is None:
                result = run_flight(spec, on_frame=publisher.frame, **kwargs)
            else:
                flown, result = bench.run(spec, tlog_path=tlog_path, fly=run_flight, on_frame=publisher.frame, **kwargs)
                spec = flown
            for ev in result.events:
                publisher.put({"type": "event", "run_id": run_id, **ev.model_dump(mode="json")})
            if result.end_reason == LINK_LOST:
                # the flight computer went away: the data up to the loss is kept, the run is not assessed
                status, outcome = RunStatus.failed.value, "error"
                lost = next((e for e in result.events if e.kind == "link"), None)
                error = f"flight-computer link lost at t={result.end_time_s:.2f} s" + (
                    f": {lost.reason}" if lost is not None and lost.reason else ""
                )
            else:
                with new_session() as s:
                    baseline_id = s.scalar(select(Run.baseline_run_id).where(Run.id == run_id))
                baseline = load_result(run_id=baseline_id) if baseline_id else None
                o, m = assess_run(run=result, baseline=baseline, mission=spec.mission)
                outcome, metrics = str(o), m.model_dump(mode="json")
        except RunRefused as exc:  # flown, but not a flight outcome (non-finite state, fault never active)
            log.warning("run %s refused: %s", run_id, exc.reason)
            status, outcome, error = RunStatus.failed.value, "error", exc.reason
        except Exception as exc:
            log.exception("run %s failed", run_id)
            status, outcome = RunStatus.failed.value, "error"
            error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=5)}"
        if tlog_path.exists() and tlog_path.stat().st_size:
            tlog = tlog_path.read_bytes()
    wall = time.perf_counter() - wall0
    with session_scope() as s:
        run = s.get(Run, run_id)
        if run is None or run.task_id != task_id:
            publisher.close("superseded")
            return "superseded"
        if result is not None:
            run_service.store_result(
                session=s,
                run=run,
                columns=result.columns,
                events=[e.model_dump(mode="json") for e in result.events],
            )
            run.end_reason = result.end_reason
            run.extra = dict(result.extra) or None
        if flown is not None:
            run.spec = flown.model_dump(mode="json")  # as the bench flew it (its execution settings)
        if tlog is not None:
            run_service.store_tlog(session=s, run=run, data=tlog)
        if run.status == RunStatus.cancelled.value:
            status = RunStatus.cancelled.value
        else:
            run.status = status
            run.error = error
            if outcome is not None:
                run_service.set_assessment(session=s, run=run, outcome=outcome, metrics=metrics or {})
            run.finished_at = utcnow()
        run.wall_time_s = wall
        worker_service.set_current(session=s, name=worker_name, run_id=None)
    publisher.close(status, outcome=outcome)
    _advance(run_id=run_id)
    return status
