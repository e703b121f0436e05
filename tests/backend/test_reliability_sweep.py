"""Reconciliation, claims and probes without worker processes, on SQLite and PostgreSQL.

The broker is real: the embedded SQLite (kombu SQLAlchemy) broker in the test's folder, so the messages the
flows send are really stored, and "a message the broker lost" is a message really deleted from it (what a
Redis restarted without persistence does). The fault tests with real processes are in test_reliability.py.
"""

import sqlite3
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event, select
from support.net import free_port
from support.services import ADMIN_PASSWORD, SMALL_SPEC, configure, forget_login_failures, login

from backend import flows
from backend.core.config import get_settings
from backend.core.db import get_engine, reset_caches, session_scope, utcnow
from backend.main import create_app
from backend.runs.models import Run, RunEvent
from backend.taskqueue import dispatch
from backend.workers import service as worker_service


@pytest.fixture
def broker_dir(db_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Settings on `db_url` with the real embedded broker in `tmp_path`; re-sending as soon as a message is lost."""
    configure(monkeypatch, db_url, DATA_DIR=str(tmp_path), RESEND_AFTER_S="0", MAX_RUN_RESENDS="2")
    dispatch.set_dispatcher(None)
    return tmp_path


def _start(spec: dict[str, Any]) -> int:
    with session_scope() as s:
        return flows.create_campaign(session=s, data=spec, queue="sitl", user=None, start=True).id


def _queued(cid: int) -> list[Run]:
    with session_scope() as s:
        return list(s.scalars(select(Run).where(Run.campaign_id == cid, Run.status == "queued").order_by(Run.id)))


def _run(run_id: int) -> Run:
    with session_scope() as s:
        run = s.get(Run, run_id)
        assert run is not None
        return run


def _events(run_id: int, name: str) -> list[RunEvent]:
    with session_scope() as s:
        return list(s.scalars(select(RunEvent).where(RunEvent.run_id == run_id, RunEvent.name == name)))


def _lose_messages(folder: Path) -> int:
    """Delete every message of the embedded broker, as a broker restarted without persistence would."""
    with sqlite3.connect(folder / "broker.sqlite") as conn:
        return conn.execute("DELETE FROM kombu_message").rowcount


def _reconcile() -> list[int]:
    with session_scope() as s:
        return flows.reconcile(session=s)


def test_a_lost_message_is_sent_again_then_the_run_fails_with_the_reason(broker_dir: Path) -> None:
    cid = _start({**SMALL_SPEC, "name": "lost"})
    (base,) = _queued(cid)
    assert dispatch.waiting_task_ids(["sitl"]) >= {base.task_id}
    assert base.id not in _reconcile()  # its message is waiting: nothing to do
    task_ids = {base.task_id}
    for n in (1, 2):
        assert _lose_messages(broker_dir) >= 1
        assert base.id in _reconcile()
        run = _run(base.id)
        assert run.status == "queued" and run.task_id not in task_ids
        assert run.attempt == 1  # a re-send is not an attempt: the run never flew
        assert run.task_id in dispatch.waiting_task_ids(["sitl"])  # sent again, under its new task id
        resent = _events(base.id, "resent")
        assert len(resent) == n and "not waiting in sitl" in resent[0].reason
        task_ids.add(str(run.task_id))
    _lose_messages(broker_dir)
    assert base.id in _reconcile()
    run = _run(base.id)
    assert run.status == "failed" and run.outcome == "error"
    assert run.error is not None and "gave up after 2 re-sends" in run.error


def test_a_run_queued_less_than_the_resend_delay_is_left_alone(
    broker_dir: Path, db_url: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    configure(monkeypatch, db_url, DATA_DIR=str(broker_dir), RESEND_AFTER_S="3600")
    cid = _start({**SMALL_SPEC, "name": "young"})
    (base,) = _queued(cid)
    _lose_messages(broker_dir)
    assert base.id not in _reconcile()
    assert _run(base.id).task_id == base.task_id


def test_an_old_message_of_a_re_sent_run_is_stale(broker_dir: Path) -> None:
    cid = _start({**SMALL_SPEC, "name": "stale"})
    (base,) = _queued(cid)
    old = str(base.task_id)
    _lose_messages(broker_dir)
    _reconcile()
    with session_scope() as s:
        assert flows.claim_run(session=s, run_id=base.id, task_id=old, worker_name="w@h").verdict == "stale"
    assert _run(base.id).status == "queued"


def test_claim_drops_duplicates_and_takes_over_only_a_lapsed_lease(broker_dir: Path) -> None:
    cid = _start({**SMALL_SPEC, "name": "claims"})
    (base,) = _queued(cid)
    task = str(base.task_id)
    with session_scope() as s:
        assert flows.claim_run(session=s, run_id=base.id, task_id=task, worker_name="w1@h").verdict == "go"
    with session_scope() as s:  # the same message again while w1 flies it (a broker's redelivery)
        assert flows.claim_run(session=s, run_id=base.id, task_id=task, worker_name="w2@h").verdict == "duplicate"
    run = _run(base.id)
    assert run.worker_name == "w1@h" and run.attempt == 1
    with session_scope() as s:  # w1's process died: its lease lapses, and the redelivery takes the run over
        row = s.get(Run, base.id)
        assert row is not None
        row.alive_at = utcnow() - timedelta(seconds=120)
    with session_scope() as s:
        assert flows.claim_run(session=s, run_id=base.id, task_id=task, worker_name="w2@h").verdict == "go"
    run = _run(base.id)
    assert run.worker_name == "w2@h" and run.attempt == 2
    assert "w1@h" in _events(base.id, "redelivered")[0].reason
    with session_scope() as s:
        row = s.get(Run, base.id)
        assert row is not None
        flows.fail_run(session=s, run=row, reason="test")
    with session_scope() as s:
        assert flows.claim_run(session=s, run_id=base.id, task_id=task, worker_name="w3@h").verdict == "done"


def test_the_reaper_takes_back_a_run_whose_lease_lapsed_on_a_live_worker(broker_dir: Path) -> None:
    cid = _start({**SMALL_SPEC, "name": "lease"})
    (base,) = _queued(cid)
    with session_scope() as s:
        worker_service.register(session=s, name="w@h", kind="sitl", bench=None, hostname="h", pid=1, concurrency=2)
    with session_scope() as s:
        flows.claim_run(session=s, run_id=base.id, task_id=str(base.task_id), worker_name="w@h")
    with session_scope() as s:
        assert base.id not in flows.reap(session=s)  # heartbeat and lease fresh
    with session_scope() as s:
        row = s.get(Run, base.id)
        assert row is not None
        row.alive_at = utcnow() - timedelta(seconds=120)
        worker_service.heartbeat(session=s, name="w@h")  # the worker itself lives on
    with session_scope() as s:
        assert base.id in flows.reap(session=s)
    run = _run(base.id)
    assert run.status == "queued" and run.attempt == 2 and run.task_id != base.task_id
    assert "stopped flying it" in _events(base.id, "requeued")[0].reason
    assert run.task_id in dispatch.waiting_task_ids(["sitl"])


@pytest.fixture
def app_client(broker_dir: Path) -> Any:
    """A TestClient on the real embedded broker (no dispatch capture)."""
    with TestClient(create_app()) as c:
        forget_login_failures()
        yield c
    reset_caches()


def test_starting_a_campaign_while_the_broker_is_down_succeeds_and_reconciles(
    app_client: Any, broker_dir: Path, db_url: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    headers = login(app_client, "admin", ADMIN_PASSWORD)
    dead = f"redis://127.0.0.1:{free_port()}/0"
    configure(monkeypatch, db_url, DATA_DIR=str(broker_dir), RESEND_AFTER_S="0", BROKER_URL=dead)
    r = app_client.post(
        "/api/v1/campaigns", json={**SMALL_SPEC, "name": "no-broker"}, params={"start": "true"}, headers=headers
    )
    assert r.status_code == 201, r.text
    (base,) = _queued(r.json()["id"])
    ready = app_client.get("/readyz")
    assert ready.status_code == 503 and ready.json()["database"]["ok"] and not ready.json()["broker"]["ok"]
    with pytest.raises(dispatch.BROKER_ERRORS):
        _reconcile()  # the broker cannot be listed: nothing is changed
    assert _run(base.id).task_id == base.task_id
    monkeypatch.delenv("UAVSIM_BROKER_URL")  # the broker is back
    configure(monkeypatch, db_url, DATA_DIR=str(broker_dir), RESEND_AFTER_S="0")
    assert app_client.get("/readyz").status_code == 200
    assert base.id in _reconcile()
    assert _run(base.id).task_id in dispatch.waiting_task_ids(["sitl"])


def test_readyz_and_api_calls_while_the_database_is_down(
    app_client: Any, broker_dir: Path, db_url: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    ok = app_client.get("/readyz")
    assert ok.status_code == 200, ok.text
    body = ok.json()
    assert body["status"] == "ready" and body["database"]["ok"] and body["broker"]["ok"]
    assert body["database"]["error"] is None
    dead = f"postgresql://postgres@127.0.0.1:{free_port()}/uavsim"  # nothing listens there
    configure(monkeypatch, dead, DATA_DIR=str(broker_dir))
    down = app_client.get("/readyz")
    assert down.status_code == 503
    assert down.json()["status"] == "unavailable" and not down.json()["database"]["ok"]
    assert down.json()["broker"]["ok"] and "OperationalError" in down.json()["database"]["error"]
    assert app_client.get("/healthz").status_code == 200  # liveness is not readiness
    r = app_client.post("/api/v1/auth/token", data={"username": "admin", "password": ADMIN_PASSWORD})
    assert r.status_code == 503 and r.headers["Retry-After"] == "5"
    assert r.json()["message"] == "database unavailable, try again later"


def test_the_campaign_list_counts_progress_in_one_query(app_client: Any, broker_dir: Path) -> None:
    headers = login(app_client, "admin", ADMIN_PASSWORD)
    for i in range(4):
        r = app_client.post("/api/v1/campaigns", json={**SMALL_SPEC, "name": f"page-{i}"}, headers=headers)
        assert r.status_code == 201
    statements: list[str] = []

    def seen(_conn: Any, _cursor: Any, statement: str, *_: Any) -> None:
        statements.append(statement)

    engine = get_engine(get_settings().DATABASE_URL)  # the engine the sessions use
    event.listen(engine, "before_cursor_execute", seen)
    try:
        page = app_client.get("/api/v1/campaigns", params={"limit": 4}, headers=headers).json()
    finally:
        event.remove(engine, "before_cursor_execute", seen)
    assert len(page["items"]) == 4 and all(c["progress"]["total"] == c["n_runs"] > 0 for c in page["items"])
    assert all(c["progress"]["pending"] == c["n_runs"] for c in page["items"])
    on_runs = [q for q in statements if "FROM runs" in q]
    assert len(on_runs) == 1, on_runs
