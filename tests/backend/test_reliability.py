"""Infrastructure faults with real processes: no run is stranded, none is flown twice (docs/deploy.md "Outages").

Real Celery worker processes fly real (JSBSim, paced to real time) runs; what fails is real too: a private
Redis SIGKILLed and restarted, a private PostgreSQL restarted, a worker SIGKILLed while it holds a message it
has not started. The shared PostgreSQL and Redis are never touched. After recovery every run of the campaign
ends completed, or failed with the reason, within 2 minutes.
"""

import os
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sqlalchemy import select
from support.private import PrivatePostgres, PrivateRedis
from support.services import LIVE_SPEC, redis_test_url
from support.stack import Stack

from backend.core.db import new_session, reset_caches, session_scope
from backend.core.migrate import upgrade
from backend.runs.models import Run
from backend.taskqueue import dispatch
from backend.timeseries import service as ts
from backend.timeseries.plan import to_stored
from sim_worker.engine.run import run_flight
from sim_worker.specs.run import RunSpec

RECOVERY_S = 120.0
# the sweep every second, a lost message re-sent after 3 s, workers judged silent after 4 s
FAULT_SETTINGS = {"RESEND_AFTER_S": "3", "DB_RETRY_S": "90", "RETRY_AFTER_S": "7"}
# a baseline and three fault runs that wait on it: the outage strikes between queued, running and stored
FOUR_RUNS: dict[str, Any] = {
    **LIVE_SPEC,
    "faults": [{"id": "servo.stuck", "onset_time_s": t} for t in (3.0, 4.0, 5.0)],
}


def _runs(stack: Stack, cid: int) -> list[dict[str, Any]]:
    r = stack.http.get("/api/v1/runs", params={"campaign_id": cid, "limit": 1000})
    assert r.status_code == 200, r.text
    return list(r.json()["items"])


def _wait(what: str, cond: Any, timeout: float = 60.0) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = cond()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def _assert_all_ended_once(stack: Stack, cid: int, n_runs: int) -> list[dict[str, Any]]:
    """Every run ended (completed, or failed with a reason), each flown to one end, none left behind."""
    runs = _runs(stack, cid)
    assert len(runs) == n_runs
    for r in runs:
        assert r["status"] in ("completed", "failed"), r
        if r["status"] == "failed":
            assert r["error"], r
        detail = stack.http.get(f"/api/v1/runs/{r['id']}").json()
        ends = [e for e in detail["events"] if e["kind"] == "end"]
        if r["status"] == "completed":
            assert len(ends) == 1 and r["n_samples"] > 0, detail["events"]
    return runs


def _assert_same_as_core(stack: Stack, run_id: int) -> None:
    """The run's stored series are the core's, flying its stored spec here (unpaced: pacing only waits)."""
    detail = stack.http.get(f"/api/v1/runs/{run_id}").json()
    spec = RunSpec.model_validate(detail["spec"])
    flown = run_flight(spec.model_copy(update={"execution": spec.execution.model_copy(update={"pacing": "fast"})}))
    # compared as stored (docs/timeseries.md, storage plan): a baseline bit for bit
    local = to_stored(flown.columns, lossless=detail["is_baseline"])
    with new_session() as s:
        stored = ts.load_columns(session=s, run_id=run_id)
    assert list(stored) == list(local)
    for name, col in local.items():
        assert np.array_equal(col, stored[name], equal_nan=True), f"run {run_id}: {name} differs from the core's"


def _close(stack: Stack | None) -> None:
    if stack is not None:
        stack.close()
    reset_caches()


def test_redis_killed_mid_campaign_and_restarted(db_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Redis (no persistence) dies while the baseline flies: the fault runs queued at its end are never sent,
    and whatever was in Redis is gone. Once it is back, reconciliation sends them again."""
    red = PrivateRedis(tmp_path / "redis")
    stack = None
    try:
        stack = Stack(db_url, tmp_path, monkeypatch, redis_url=red.url, settings=FAULT_SETTINGS)
        stack.start_worker("r1")
        stack.start_worker("r2")
        c = stack.http.post("/api/v1/campaigns", json={**FOUR_RUNS, "name": "redis-kill"}, params={"start": "true"})
        assert c.status_code == 201, c.text
        cid, n_runs = c.json()["id"], c.json()["n_runs"]
        base = stack.wait_run_status(cid, "running")
        red.kill()
        # the baseline is stored while the broker is down; its dependents are queued in the database only
        _wait("the baseline to end", lambda: stack.http.get(f"/api/v1/runs/{base['id']}").json()["finished_at"])
        ready = stack.http.get("/readyz")
        assert ready.status_code == 503 and ready.json()["database"]["ok"] and not ready.json()["broker"]["ok"]
        queued = [r for r in _runs(stack, cid) if r["status"] == "queued"]
        assert queued, "the fault runs were queued while the broker was down"
        time.sleep(2.0)
        red.start()
        recovered = time.monotonic()
        assert stack.http.get("/readyz").status_code == 200
        done = stack.wait_campaign(cid, timeout=RECOVERY_S)
        assert time.monotonic() - recovered < RECOVERY_S
        assert done["progress"]["done"] == done["progress"]["total"] == n_runs
        runs = _assert_all_ended_once(stack, cid, n_runs)
        assert sum(r["status"] == "completed" for r in runs) == n_runs, runs
        resent = stack.http.get(f"/api/v1/runs/{queued[0]['id']}").json()["events"]
        assert any(e["name"] == "resent" for e in resent), resent
        _assert_same_as_core(stack, queued[0]["id"])
    finally:
        _close(stack)
        red.close()


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(p) for p in (task / "children").read_text().split()]
    return out


def test_a_worker_killed_holding_an_unstarted_message(
    db_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The worker's pool process is frozen, so the message it is handed is never started (never claimed); the
    worker is then SIGKILLed. The run, still queued, is re-sent and flown by another worker."""
    stack = None
    try:
        stack = Stack(db_url, tmp_path, monkeypatch, settings=FAULT_SETTINGS)
        holder = stack.start_worker("holder")
        _wait(
            "the holder to register",
            lambda: any(w["name"].startswith("holder@") for w in stack.http.get("/api/v1/workers").json()),
        )
        pool = _wait("the holder's pool process", lambda: _children(holder.pid))
        for pid in pool:
            os.kill(pid, signal.SIGSTOP)
        c = stack.http.post("/api/v1/campaigns", json={**LIVE_SPEC, "name": "held"}, params={"start": "true"})
        assert c.status_code == 201, c.text
        cid, n_runs = c.json()["id"], c.json()["n_runs"]
        (victim,) = [r for r in _runs(stack, cid) if r["status"] == "queued"]
        # delivered to the holder: no longer waiting in the broker, and not claimed
        with session_scope() as s:
            task_id = s.scalar(select(Run.task_id).where(Run.id == victim["id"]))
        assert task_id
        _wait("the holder to take the message", lambda: task_id not in dispatch.waiting_task_ids(["sitl"]))
        time.sleep(1.0)
        assert stack.http.get(f"/api/v1/runs/{victim['id']}").json()["status"] == "queued"
        os.killpg(holder.pid, signal.SIGKILL)
        holder.wait(10)
        killed = time.monotonic()
        stack.start_worker("rescuer")
        done = stack.wait_campaign(cid, timeout=RECOVERY_S)
        assert time.monotonic() - killed < RECOVERY_S
        assert done["status"] == "completed", done
        _assert_all_ended_once(stack, cid, n_runs)
        run = stack.http.get(f"/api/v1/runs/{victim['id']}").json()
        assert run["status"] == "completed" and run["worker_name"].startswith("rescuer@")
        assert run["attempt"] == 1  # it never flew before: a re-send is not a new attempt
        assert any(e["name"] == "resent" and "not claimed" in e["reason"] for e in run["events"]), run["events"]
    finally:
        _close(stack)


def test_postgresql_restarted_mid_campaign(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A private PostgreSQL is stopped for about 8 s while runs fly and others wait: the API answers 503 with
    Retry-After and /readyz says which dependency is down; the workers wait for the database instead of
    burning their messages; afterwards every run ends."""
    pg = PrivatePostgres()
    stack = None
    try:
        upgrade(pg.url)
        stack = Stack(pg.url, tmp_path, monkeypatch, redis_url=redis_test_url(), settings=FAULT_SETTINGS)
        stack.start_worker("p1")
        stack.start_worker("p2")
        c = stack.http.post("/api/v1/campaigns", json={**FOUR_RUNS, "name": "pg-restart"}, params={"start": "true"})
        assert c.status_code == 201, c.text
        cid, n_runs = c.json()["id"], c.json()["n_runs"]
        base = stack.wait_run_status(cid, "running")
        _wait("the baseline to end", lambda: stack.http.get(f"/api/v1/runs/{base['id']}").json()["finished_at"])
        flying = stack.wait_run_status(cid, "running")  # fault runs flying, one still queued
        pg.stop()
        down = time.monotonic()
        ready = stack.http.get("/readyz")
        assert ready.status_code == 503, ready.text
        assert not ready.json()["database"]["ok"] and ready.json()["broker"]["ok"]
        r = stack.http.get(f"/api/v1/campaigns/{cid}")
        assert r.status_code == 503 and r.headers["Retry-After"] == "7", r.text
        assert stack.http.get("/healthz").status_code == 200
        time.sleep(max(0.0, 8.0 - (time.monotonic() - down)))
        pg.start()
        recovered = time.monotonic()
        _wait("readiness", lambda: stack.http.get("/readyz").status_code == 200, timeout=30)
        done = stack.wait_campaign(cid, timeout=RECOVERY_S)
        assert time.monotonic() - recovered < RECOVERY_S
        assert done["progress"]["done"] == done["progress"]["total"] == n_runs
        runs = _assert_all_ended_once(stack, cid, n_runs)
        assert sum(r["status"] == "completed" for r in runs) == n_runs, runs
        _assert_same_as_core(stack, flying["id"])  # flown across the outage, stored after it
    finally:
        _close(stack)
        pg.close()


def test_redis_with_persistence_killed_while_runs_wait(
    db_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Redis with an append-only file dies while fault runs fly and one waits in the queue: the waiting message
    survives the restart, so it is flown from the queue, not sent again; nothing is flown twice."""
    red = PrivateRedis(tmp_path / "redis", persist=True)
    stack = None
    try:
        stack = Stack(db_url, tmp_path, monkeypatch, redis_url=red.url, settings=FAULT_SETTINGS)
        stack.start_worker("a1")
        stack.start_worker("a2")
        c = stack.http.post("/api/v1/campaigns", json={**FOUR_RUNS, "name": "redis-aof"}, params={"start": "true"})
        assert c.status_code == 201, c.text
        cid, n_runs = c.json()["id"], c.json()["n_runs"]

        def one_waits() -> list[dict[str, Any]]:
            runs = _runs(stack, cid)
            flying = [r for r in runs if r["status"] == "running" and not r["is_baseline"]]
            return [r for r in runs if r["status"] == "queued"] if len(flying) == 2 else []

        (waiting,) = _wait("two fault runs flying and one waiting", one_waits)
        with session_scope() as s:
            task_id = s.scalar(select(Run.task_id).where(Run.id == waiting["id"]))
        assert task_id in dispatch.waiting_task_ids(["sitl"])
        time.sleep(1.5)  # the append-only file is written every second
        red.kill()
        time.sleep(3.0)
        red.start()
        recovered = time.monotonic()
        done = stack.wait_campaign(cid, timeout=RECOVERY_S)
        assert time.monotonic() - recovered < RECOVERY_S
        assert done["progress"]["done"] == done["progress"]["total"] == n_runs
        runs = _assert_all_ended_once(stack, cid, n_runs)
        assert sum(r["status"] == "completed" for r in runs) == n_runs, runs
        run = stack.http.get(f"/api/v1/runs/{waiting['id']}").json()
        assert run["attempt"] == 1 and not [e for e in run["events"] if e["kind"] == "retry"], run["events"]
    finally:
        _close(stack)
        red.close()
