"""A real Celery worker process runs a small campaign end to end; live WebSocket; SIGKILL recovery.

SQLite runs in embedded mode (SQLite broker, live frames over HTTP to the API); PostgreSQL runs against Redis
(broker and live streams). The worker flies the real simulation core, paced to real time.
"""

import json
import os
import signal
import threading
import time
from typing import Any

from support.services import LIVE_SPEC
from support.stack import Stack
from websockets.sync.client import connect


def _ws_collect(stack: Stack, run_id: int, out: list[dict[str, Any]], max_s: float = 120) -> None:
    url = stack.base.replace("http", "ws") + f"/api/v1/ws/runs/{run_id}?token={stack.token}"
    with connect(url, open_timeout=10) as ws:
        deadline = time.monotonic() + max_s
        while time.monotonic() < deadline:
            try:
                msg = json.loads(ws.recv(timeout=max_s))
            except Exception:
                return
            msg["_recv"] = time.time()
            out.append(msg)
            if msg.get("type") == "end":
                return


def test_campaign_end_to_end_with_live_stream(stack: Stack) -> None:
    stack.start_worker("w1")
    spec = {**LIVE_SPEC, "name": "e2e"}
    c = stack.http.post("/api/v1/campaigns", json=spec, params={"start": "true"}).json()
    base = stack.wait_run_status(c["id"], "running")
    live: list[dict[str, Any]] = []
    t = threading.Thread(target=_ws_collect, args=(stack, base["id"], live), daemon=True)
    t.start()
    time.sleep(1.0)
    late: list[dict[str, Any]] = []
    t2 = threading.Thread(target=_ws_collect, args=(stack, base["id"], late), daemon=True)
    t2.start()
    done = stack.wait_campaign(c["id"])
    t.join(30)
    t2.join(30)
    assert done["status"] == "completed", done
    assert done["progress"]["completed"] == 2
    runs = stack.http.get("/api/v1/runs", params={"campaign_id": c["id"]}).json()["items"]
    for r in runs:
        assert r["outcome"] in ("nominal", "degraded", "mission_failed", "lost_control"), r
        assert r["n_samples"] > 0 and r["worker_name"] and r["started_at"] and r["finished_at"]
    fault = next(r for r in runs if not r["is_baseline"])
    assert fault["started_at"] >= next(r for r in runs if r["is_baseline"])["finished_at"]
    ts = stack.http.get(f"/api/v1/runs/{fault['id']}/timeseries", params={"max_points": 200}).json()
    assert ts["channels"]
    report = stack.http.get(f"/api/v1/campaigns/{c['id']}/report").json()
    assert set(report["matrix"]) == {"servo.stuck"}
    workers = stack.http.get("/api/v1/workers").json()
    assert any(w["name"].startswith("w1@") and w["alive"] for w in workers)
    # live: frames and events, an end; the late joiner got the recent past first
    frames = [m for m in live if m.get("type") == "frame"]
    assert live[0]["type"] == "hello" and len(frames) >= 10, live[:5]
    assert any(m.get("type") == "event" for m in live)
    assert live[-1]["type"] == "end"
    late_frames = [m for m in late if m.get("type") == "frame"]
    assert late_frames and late_frames[0]["t_s"] <= frames[len(frames) // 4]["t_s"] + 5


def test_sigkilled_worker_run_is_retried_and_campaign_finishes(stack: Stack) -> None:
    w1 = stack.start_worker("doomed")
    spec = {**LIVE_SPEC, "name": "kill"}
    r = stack.http.post("/api/v1/campaigns", json=spec, params={"start": "true"})
    assert r.status_code == 201, r.text
    c = r.json()
    victim = stack.wait_run_status(c["id"], "running")
    time.sleep(0.3)
    os.killpg(w1.pid, signal.SIGKILL)
    w1.wait(10)
    stack.start_worker("rescuer")
    done = stack.wait_campaign(c["id"], timeout=240)
    assert done["status"] in ("completed", "failed"), done
    run = stack.http.get(f"/api/v1/runs/{victim['id']}").json()
    retried = [e for e in run["events"] if e["kind"] in ("retry", "error")]
    assert retried and "doomed" in retried[0]["reason"], run["events"]
    if run["status"] == "completed":
        assert run["attempt"] >= 2 and run["worker_name"].startswith("rescuer@")
    else:
        assert run["error"]
    assert done["progress"]["done"] == done["progress"]["total"]
