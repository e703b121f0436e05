"""Cancel a campaign while one of its runs is really flying on a real Celery worker process.

The runs are paced to real time (20 s of flight each), one worker process flies one run at a time and the
other runs wait on the queue. Cancel: the campaign is cancelled at once, the flying run stops within a few
seconds (the worker's `should_stop` polls the run's status), the queued runs never start, and every run
records a `cancel` event. On SQLite (embedded broker) and PostgreSQL + Redis.
"""

import json
import threading
import time
from datetime import datetime
from typing import Any

import pytest
from support.stack import Stack
from websockets.sync.client import connect

FLIGHT_S = 20.0
CANCEL_SPEC: dict[str, Any] = {
    "name": "cancel-me",
    "mission": {"name": "tiny", "max_duration_s": FLIGHT_S},
    "seed": 5,
    "baselines": False,  # every run is queued at start: one flies, the others wait in the queue
    "faults": [{"id": "servo.stuck", "onset_time_s": t} for t in (4.0, 6.0, 8.0)],
    "execution": {"record_rate_hz": 25, "pacing": "realtime"},
}


def _ws_end(stack: Stack, run_id: int, out: list[dict[str, Any]], flown_s: list[float]) -> None:
    """Collect the run's `end` message into `out`; `flown_s` holds the flight time of the latest frame."""
    url = stack.base.replace("http", "ws") + f"/api/v1/ws/runs/{run_id}?token={stack.token}"
    with connect(url, open_timeout=10) as ws:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                msg = json.loads(ws.recv(timeout=60))
            except Exception:
                return
            if msg.get("type") == "frame":
                flown_s.append(float(msg["t_s"]))
            if msg.get("type") == "end":
                msg["_recv"] = time.monotonic()
                out.append(msg)
                return


def _ts(s: str) -> float:
    return datetime.fromisoformat(s.replace("Z", "+00:00")).timestamp()


def test_cancel_while_a_run_is_flying(stack: Stack) -> None:
    stack.start_worker("cancel", concurrency=1)
    r = stack.http.post("/api/v1/campaigns", json=CANCEL_SPEC, params={"start": "true"})
    assert r.status_code == 201, r.text
    cid = r.json()["id"]
    flying = stack.wait_run_status(cid, "running", timeout=90)
    ends: list[dict[str, Any]] = []
    flown_s: list[float] = []
    watcher = threading.Thread(target=_ws_end, args=(stack, flying["id"], ends, flown_s), daemon=True)
    watcher.start()
    # well into the flight, far from its 20 s end: a run is `running` from its claim, and its first run in a
    # fresh worker process spends a few seconds setting up (imports, trim, the diagnoser) before it flies
    deadline = time.monotonic() + 30
    while not flown_s or flown_s[-1] < 2.0:
        assert time.monotonic() < deadline, f"the running run flew no 2 s in 30 s: {flown_s[-3:]}"
        time.sleep(0.05)
    runs = stack.http.get("/api/v1/runs", params={"campaign_id": cid}).json()["items"]
    assert [x["status"] for x in runs].count("running") == 1, runs
    waiting = [x for x in runs if x["id"] != flying["id"]]
    assert len(waiting) == 2 and all(x["status"] == "queued" for x in waiting), waiting

    t_cancel = time.monotonic()
    r = stack.http.post(f"/api/v1/campaigns/{cid}/cancel", json={"reason": "operator abort"})
    assert r.status_code == 200, r.text
    c = r.json()
    assert c["status"] == "cancelled" and c["cancel_reason"] == "operator abort", c
    assert c["progress"]["cancelled"] == 3 and c["progress"]["done"] == 3, c
    # a second cancel is a conflict, not a 500
    again = stack.http.post(f"/api/v1/campaigns/{cid}/cancel")
    assert again.status_code == 409 and again.json()["detail"], again.text

    # the flying run stops within a few seconds: its worker stores what it flew and lets go of it
    deadline = t_cancel + 8
    while True:
        run = stack.http.get(f"/api/v1/runs/{flying['id']}").json()
        if run["wall_time_s"] is not None:
            break
        assert time.monotonic() < deadline, f"the running run did not stop: {run}"
        time.sleep(0.1)
    stopped_after = time.monotonic() - t_cancel
    assert run["status"] == "cancelled" and run["outcome"] is None, run
    flown = time.time() - _ts(run["started_at"])  # wall time since it took off (real-time pacing)
    assert run["wall_time_s"] < FLIGHT_S - 5 and run["wall_time_s"] < flown, run
    assert 0 < run["n_samples"] < (FLIGHT_S - 5) * 25, run  # a partial flight, not the whole 20 s
    series = stack.http.get(f"/api/v1/runs/{flying['id']}/timeseries", params={"channels": "alt_m"}).json()
    assert series["channels"]["alt_m"]["t_s"][-1] < FLIGHT_S - 5, series["channels"]["alt_m"]["t_s"][-1]
    cancel_events = [e for e in run["events"] if e["kind"] == "cancel"]
    assert len(cancel_events) == 1 and cancel_events[0]["name"] == "running", run["events"]
    assert cancel_events[0]["reason"] == "operator abort"
    watcher.join(15)
    assert ends and ends[0]["status"] == "cancelled", ends  # the live stream says so too
    print(f"\n[cancel] running run stopped {stopped_after:.2f} s after the cancel request")

    # the worker is free again, and the queued runs are never flown (give it time to see their messages)
    time.sleep(3.0)
    workers = [w for w in stack.http.get("/api/v1/workers").json() if w["name"].startswith("cancel@")]
    assert workers and workers[0]["current_run_id"] is None, workers
    for w in waiting:
        run = stack.http.get(f"/api/v1/runs/{w['id']}").json()
        assert run["status"] == "cancelled", run
        assert run["started_at"] is None and run["worker_name"] is None and run["wall_time_s"] is None, run
        assert run["n_samples"] == 0, run
        ev = [e for e in run["events"] if e["kind"] == "cancel"]
        assert len(ev) == 1 and ev[0]["name"] == "queued" and ev[0]["reason"] == "operator abort", run["events"]
    c = stack.http.get(f"/api/v1/campaigns/{cid}").json()
    assert c["status"] == "cancelled" and c["progress"]["cancelled"] == 3 and c["progress"]["running"] == 0, c
    # a cancelled campaign can be deleted, and cloned into a fresh draft
    clone = stack.http.post(f"/api/v1/campaigns/{cid}/clone")
    assert clone.status_code == 201 and clone.json()["status"] == "draft", clone.text
    assert stack.http.delete(f"/api/v1/campaigns/{cid}").status_code == 204
    assert stack.http.get(f"/api/v1/runs/{flying['id']}").status_code == 404


def test_a_write_is_committed_before_its_response(stack: Stack, monkeypatch: pytest.MonkeyPatch) -> None:
    """A client that gets its 2xx and reads at once sees the change (the request's session commits first).

    Commits are slowed down so that a commit made after the response was sent would lose the race every time.
    """
    from sqlalchemy.orm import Session

    commit = Session.commit

    def slow_commit(self: Session) -> None:
        time.sleep(0.3)
        commit(self)

    monkeypatch.setattr(Session, "commit", slow_commit)
    spec = {**CANCEL_SPEC, "name": "consistency"}
    for _ in range(2):
        r = stack.http.post("/api/v1/campaigns", json=spec)
        assert r.status_code == 201, r.text
        cid = r.json()["id"]
        assert stack.http.get(f"/api/v1/campaigns/{cid}").status_code == 200
        assert stack.http.delete(f"/api/v1/campaigns/{cid}").status_code == 204
        assert stack.http.get(f"/api/v1/campaigns/{cid}").status_code == 404
