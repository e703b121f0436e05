"""The damage analysis in the service: a real worker stack stores each run's judgement, the API serves it and the
campaign's scores, and the live view gets the fault onset and the online detection while the run flies.

SQLite runs embedded (live over HTTP), PostgreSQL against Redis, as in test_worker_e2e.py.
"""

import json
import threading
import time
from typing import Any

from support.services import LIVE_SPEC
from support.stack import Stack
from websockets.sync.client import connect

from backend.core.db import session_scope, utcnow
from backend.runs import service as run_service
from backend.runs.models import Run


def _running_fault_run(stack: Stack, cid: int, timeout: float = 120) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        runs = stack.http.get("/api/v1/runs", params={"campaign_id": cid}).json()["items"]
        fault = next((r for r in runs if not r["is_baseline"]), None)
        if fault is not None and fault["status"] == "running":
            return fault
        time.sleep(0.05)
    raise AssertionError(f"the fault run of campaign {cid} never ran")


def _watch(stack: Stack, run_id: int, out: list[dict[str, Any]]) -> None:
    """Collect the run's live messages; note the run's stored status when the fault onset arrives."""
    url = stack.base.replace("http", "ws") + f"/api/v1/ws/runs/{run_id}?token={stack.token}"
    with connect(url, open_timeout=10) as ws:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            msg = json.loads(ws.recv(timeout=120))
            if msg.get("type") == "event" and msg.get("kind") == "fault_onset":
                msg["_status_then"] = stack.http.get(f"/api/v1/runs/{run_id}").json()["status"]
            out.append(msg)
            if msg.get("type") == "end":
                return


def test_a_fault_run_is_judged_stored_scored_and_seen_live(stack: Stack) -> None:
    stack.start_worker("dx")
    c = stack.http.post("/api/v1/campaigns", json={**LIVE_SPEC, "name": "dx"}, params={"start": "true"}).json()
    fault = _running_fault_run(stack, c["id"])
    live: list[dict[str, Any]] = []
    watcher = threading.Thread(target=_watch, args=(stack, fault["id"], live), daemon=True)
    watcher.start()
    done = stack.wait_campaign(c["id"])
    watcher.join(60)
    assert done["status"] == "completed", done

    # live: the onset arrived while the run was still flying, each event once, the detection among them
    events = [m for m in live if m.get("type") == "event"]
    onset = [m for m in events if m["kind"] == "fault_onset"]
    assert len(onset) == 1 and onset[0]["_status_then"] == "running", events
    assert live.index(onset[0]) < next(i for i, m in enumerate(live) if m["type"] == "end")
    keys = [(m["kind"], m["name"], m["t_s"]) for m in events]
    assert len(keys) == len(set(keys)), keys
    detections = [m for m in events if m["kind"] == "diagnosis"]
    assert len(detections) == 1 and detections[0]["t_s"] >= onset[0]["t_s"], events

    # stored: the judgement of the fault run, made by the worker after the assessment
    dx = stack.http.get(f"/api/v1/runs/{fault['id']}/diagnosis")
    assert dx.status_code == 200, dx.text
    body = dx.json()
    assert body["error"] is None and body["fault_id"] == "servo.stuck" and body["onset_s"] == onset[0]["t_s"]
    judged = body["diagnosis"]
    assert judged["detected"] and (judged["component"], judged["mode"]) == ("servo", "servo.stuck"), judged
    assert judged["detection_time_s"] >= body["onset_s"] and judged["evidence"] and judged["summary"]
    assert body["signature"], body  # it differs from its baseline
    # the online detection is the offline one (docs/diagnosis.md §3.1)
    assert abs(detections[0]["t_s"] - judged["detection_time_s"]) < 1e-6
    base = stack.http.get(f"/api/v1/runs/{fault['baseline_run_id']}/diagnosis").json()
    assert base["is_baseline"] and base["onset_s"] is None and base["signature"] is None
    assert base["diagnosis"]["diagnoser"] == judged["diagnoser"]

    # scored: the campaign's figures from the stored judgements, by the rules of `uavsim diagnose evaluate`
    s = stack.http.get(f"/api/v1/campaigns/{c['id']}/diagnosis")
    assert s.status_code == 200, s.text
    scores = s.json()
    assert (scores["runs"], scores["fault_runs"], scores["with_signature"], scores["not_analysed"]) == (2, 1, 1, 0)
    assert scores["mode_accuracy"] == 1.0 and scores["component_accuracy"] == 1.0
    # 8 s of launch and climb is outside what the shipped diagnoser was calibrated on: whatever it judged of
    # the baseline, the score counts exactly that
    assert scores["false_alarms"] == int(base["diagnosis"]["detected"])
    assert scores["confusion_mode"] == {"servo.stuck": {"servo.stuck": 1}}
    assert scores["confusion_component"] == {"servo": {"servo": 1}}
    assert scores["per_mode"]["servo.stuck"]["recall"] == 1.0
    delay = judged["detection_time_s"] - body["onset_s"]
    assert abs(scores["detection_delay_s"]["p50"] - delay) < 1e-9
    assert 0 < scores["fault_free_hours"] < LIVE_SPEC["mission"]["max_duration_s"] / 3600 + 1e-6

    # each run's scoring case is kept (docs/deploy.md "Scale"): a run that changes is scored again, and the
    # scores equal those computed from nothing
    with session_scope() as session:
        stored = session.get(Run, fault["id"])
        assert stored is not None
        stored.analysis, stored.finished_at = None, utcnow()
    again = stack.http.get(f"/api/v1/campaigns/{c['id']}/diagnosis").json()
    assert (again["runs"], again["fault_runs"], again["not_analysed"]) == (1, 0, 1), again
    run_service.forget_scoring_cases()
    with session_scope() as session:
        fresh = run_service.campaign_diagnosis(session=session, campaign_id=c["id"], campaign_name=c["name"])
    assert again == fresh.model_dump(mode="json")


def test_diagnosis_routes_refuse_unknown_and_unanalysed(stack: Stack) -> None:
    c = stack.http.post("/api/v1/campaigns", json={**LIVE_SPEC, "name": "draft"}).json()
    run = stack.http.get("/api/v1/runs", params={"campaign_id": c["id"]}).json()["items"][0]
    r = stack.http.get(f"/api/v1/runs/{run['id']}/diagnosis")
    assert r.status_code == 409 and r.json()["field"] == "status" and "pending" in r.json()["message"], r.text
    assert stack.http.get("/api/v1/runs/999999/diagnosis").status_code == 404
    assert stack.http.get("/api/v1/campaigns/999999/diagnosis").status_code == 404
    assert stack.http.get("/api/v1/runs/0/diagnosis").status_code == 422
    draft = stack.http.get(f"/api/v1/campaigns/{c['id']}/diagnosis").json()
    assert (draft["runs"], draft["not_analysed"], draft["mode_accuracy"]) == (0, 2, None)
    assert draft["confusion_mode"] == {} and draft["detection_delay_s"]["p50"] is None
