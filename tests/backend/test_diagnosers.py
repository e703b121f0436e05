"""Diagnosers as a resource (docs/diagnosis.md §7, docs/api.md "Diagnosers"): trained by a real worker from a
real campaign, evaluated, made the default; the built-in entry; files that are not diagnosers; bounds."""

import hashlib
import time
from typing import Any

from support.services import ADMIN_PASSWORD, SMALL_SPEC, login
from support.stack import Stack

from backend.campaigns.models import Campaign
from backend.core.db import session_scope
from backend.diagnosers import service
from backend.diagnosers.models import DiagnoserRow
from backend.taskqueue.diagnosers import execute_evaluation, execute_training
from backend.taskqueue.dispatch import JobMessage
from sim_worker.diagnosis.features import FEATURE_NAMES
from sim_worker.diagnosis.model import Diagnoser
from sim_worker.diagnosis.shipped import DEFAULT_PATH, default_diagnoser
from sim_worker.pipeline import run_pipeline

# one baseline, two fault modes, on the short mission: the smallest campaign a classifier learns two modes from
TRAIN_SPEC: dict[str, Any] = {
    "name": "diagnoser-training",
    "mission": "short",
    "seed": 3,
    "phases": ["level"],
    "onset_offset_s": 5.0,
    "faults": [{"id": "servo.stuck"}, {"id": "imu.bias"}],
    "execution": {"record_rate_hz": 25},
}


def _wait(stack: Stack, did: int, done: Any, timeout: float = 240) -> tuple[dict[str, Any], list[float]]:
    """Poll a diagnoser until `done(it)`; the training progress values seen on the way."""
    deadline = time.monotonic() + timeout
    seen: list[float] = []
    d: dict[str, Any] = {}
    while time.monotonic() < deadline:
        d = stack.http.get(f"/api/v1/diagnosers/{did}").json()
        seen.append(d["progress"])
        if done(d):
            return d, seen
        time.sleep(0.2)
    raise AssertionError(f"diagnoser {did} did not get there: {d}")


def test_train_evaluate_and_make_default_through_a_worker(stack: Stack) -> None:
    stack.start_worker("trainer")
    c = stack.http.post("/api/v1/campaigns", json=TRAIN_SPEC, params={"start": "true"}).json()
    done = stack.wait_campaign(c["id"])
    assert done["status"] == "completed" and done["progress"]["completed"] == 3, done

    r = stack.http.post("/api/v1/diagnosers", json={"name": "from-the-platform", "campaign_ids": [c["id"]]})
    assert r.status_code == 202, r.text
    created = r.json()
    assert created["status"] == "pending" and created["campaign_ids"] == [c["id"]] and not created["builtin"]
    d, seen = _wait(stack, created["id"], lambda x: x["status"] in ("ready", "failed"))
    assert d["status"] == "ready", d
    assert d["progress"] == 1.0 and seen == sorted(seen), seen  # progress only moves forward, up to 1
    assert d["features"] == list(FEATURE_NAMES) and d["version"] == "uavsim-diagnoser/1"
    assert d["training"]["per_mode"] == {
        "imu.bias": {"runs": 1, "detected": 1},
        "servo.stuck": {"runs": 1, "detected": 1},
    }
    assert d["training"]["baselines"] == 1 and d["training"]["campaigns"] == [c["id"]]

    # the stored file is a diagnoser the core loads, with the sha256 the API reports
    f = stack.http.get(f"/api/v1/diagnosers/{d['id']}/file")
    assert f.status_code == 200 and f.headers["content-type"] == "application/octet-stream"
    assert hashlib.sha256(f.content).hexdigest() == d["sha256"] and len(f.content) == d["size_bytes"]
    loaded = Diagnoser.from_bytes(f.content)
    assert loaded.name == "from-the-platform" and sorted(loaded.classes) == ["imu.bias", "servo.stuck"]

    r = stack.http.post(f"/api/v1/diagnosers/{d['id']}/evaluate", json={"campaign_id": c["id"]})
    assert r.status_code == 202, r.text
    assert r.json()["evaluation"]["status"] == "pending"
    d, _ = _wait(stack, d["id"], lambda x: x["evaluation"]["status"] in ("done", "failed"))
    assert d["evaluation"]["status"] == "done" and d["evaluation"]["progress"] == 1.0, d["evaluation"]
    figures = d["evaluations"][str(c["id"])]
    assert figures["campaign"] == c["id"] and figures["fault_runs"] == 2 and figures["false_alarms"] == 0
    assert figures["mode_accuracy"] == 1.0  # the runs it was trained on
    assert set(figures["confusion_mode"]) == {"imu.bias", "servo.stuck"}

    r = stack.http.post(f"/api/v1/diagnosers/{d['id']}/default")
    assert r.status_code == 200 and r.json()["is_default"], r.text
    items = stack.http.get("/api/v1/diagnosers").json()["items"]
    assert [i["id"] for i in items if i["is_default"]] == [d["id"]]
    with session_scope() as s:  # what a worker's analysis step now judges with
        assert service.current_diagnoser(session=s).name == "from-the-platform"
    assert stack.http.delete(f"/api/v1/diagnosers/{d['id']}").status_code == 409  # the default stays
    assert stack.http.post("/api/v1/diagnosers/0/default").json()["is_default"]
    with session_scope() as s:
        assert service.current_diagnoser(session=s) is default_diagnoser()
    assert stack.http.delete(f"/api/v1/diagnosers/{d['id']}").status_code == 204
    assert stack.http.get(f"/api/v1/diagnosers/{d['id']}").status_code == 404
    # a task whose diagnoser was deleted meanwhile stops without a trace
    assert execute_training(diagnoser_id=d["id"], task_id="late") == "missing"
    assert execute_evaluation(diagnoser_id=d["id"], task_id="late") == "missing"


def test_a_failing_training_says_why_and_stale_tasks_do_nothing(client: Any) -> None:
    """The job as a worker runs it: its campaign gone by the time it starts, it fails with the reason; a task
    the row no longer names (superseded) leaves the row alone."""
    with session_scope() as s:
        row = service.create_diagnoser(session=s, name="orphan", campaign_ids=[999999], user=None)
        row.task_id = "the-task"
        did = row.id
    assert execute_training(diagnoser_id=did, task_id="another-task") == "stale"
    with session_scope() as s:
        assert s.get(DiagnoserRow, did).status == "pending"  # type: ignore[union-attr]
    assert execute_training(diagnoser_id=did, task_id="the-task") == "failed"
    d = client.get(f"/api/v1/diagnosers/{did}", headers=login(client, "admin", ADMIN_PASSWORD)).json()
    assert d["status"] == "failed" and "campaign 999999 was deleted" in d["error"], d
    assert execute_training(diagnoser_id=did, task_id="the-task") == "done"  # redelivered after the end
    assert execute_evaluation(diagnoser_id=did, task_id="the-task") == "stale"
    with session_scope() as s:
        service.delete_diagnoser(session=s, row=s.get(DiagnoserRow, did))  # type: ignore[arg-type]


def test_the_built_in_entry_and_uploads(client: Any, operator: dict[str, str], viewer: dict[str, str]) -> None:
    assert client.post("/api/v1/diagnosers/0/default", headers=operator).status_code == 200
    page = client.get("/api/v1/diagnosers", headers=viewer).json()
    builtin = page["items"][0]
    assert builtin["id"] == 0 and builtin["builtin"] and builtin["is_default"] and builtin["status"] == "ready"
    shipped = DEFAULT_PATH.read_bytes()
    assert builtin["sha256"] == hashlib.sha256(shipped).hexdigest() and builtin["features"] == list(FEATURE_NAMES)
    assert client.get("/api/v1/diagnosers/0/file", headers=viewer).content == shipped
    r = client.delete("/api/v1/diagnosers/0", headers=operator)
    assert r.status_code == 409 and r.json()["field"] == "diagnoser_id"
    assert client.post("/api/v1/diagnosers/0/evaluate", json={"campaign_id": 1}, headers=operator).status_code == 409

    # files that are not diagnosers: each refused with the core's reason, nothing stored
    before = page["total"]
    for bad, why in ((b"not a zip at all", "not a zip archive"), (b"PK\x05\x06" + b"\0" * 18, "not a skops")):
        r = client.post("/api/v1/diagnosers/upload", params={"name": "bad"}, content=bad, headers=operator)
        assert r.status_code == 422 and r.json()["field"] == "file" and why in r.json()["message"], r.text
    assert client.get("/api/v1/diagnosers", headers=viewer).json()["total"] == before

    r = client.post("/api/v1/diagnosers/upload", params={"name": "copy"}, content=shipped, headers=operator)
    assert r.status_code == 201, r.text
    up = r.json()
    assert up["status"] == "ready" and up["sha256"] == builtin["sha256"] and up["campaign_ids"] == []
    assert up["training"] == builtin["training"]
    r = client.post(f"/api/v1/diagnosers/{up['id']}/default", headers=operator)
    assert r.json()["is_default"] and not client.get("/api/v1/diagnosers/0", headers=viewer).json()["is_default"]
    with session_scope() as s:
        judged_with = service.current_diagnoser(session=s)
    assert judged_with is not default_diagnoser() and judged_with.name == default_diagnoser().name
    with session_scope() as s:
        assert service.current_diagnoser(session=s) is judged_with  # loaded once per file
    assert client.post("/api/v1/diagnosers/0/default", headers=operator).status_code == 200

    # an evaluation needs a finished campaign with completed fault runs; nothing is queued otherwise
    draft = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=operator).json()
    r = client.post(f"/api/v1/diagnosers/{up['id']}/evaluate", json={"campaign_id": draft["id"]}, headers=operator)
    assert r.status_code == 409 and r.json()["field"] == "campaign_id", r.text
    with session_scope() as s:
        s.get(Campaign, draft["id"]).status = "cancelled"  # type: ignore[union-attr]
    r = client.post(f"/api/v1/diagnosers/{up['id']}/evaluate", json={"campaign_id": draft["id"]}, headers=operator)
    assert r.status_code == 422 and r.json()["field"] == "campaign_id", r.text
    assert client.get(f"/api/v1/diagnosers/{up['id']}", headers=viewer).json()["evaluation"] is None
    assert client.delete(f"/api/v1/diagnosers/{up['id']}", headers=operator).status_code == 204


def test_training_input_is_validated(client: Any, operator: dict[str, str], dispatched: Any) -> None:
    def train(body: Any) -> Any:
        return client.post("/api/v1/diagnosers", json=body, headers=operator)

    for body, field in (
        ({"name": "x", "campaign_ids": []}, "campaign_ids"),
        ({"name": "x", "campaign_ids": list(range(1, 22))}, "campaign_ids"),
        ({"name": "x", "campaign_ids": [1, 1]}, "campaign_ids"),
        ({"name": "x", "campaign_ids": [0]}, "campaign_ids[0]"),
        ({"name": "x", "campaign_ids": [2**31]}, "campaign_ids[0]"),
        ({"name": "", "campaign_ids": [1]}, "name"),
        ({"name": "a\nb", "campaign_ids": [1]}, "name"),
        ({"name": "x" * 201, "campaign_ids": [1]}, "name"),
        ({"name": "x", "campaign_ids": [1], "extra": 1}, "extra"),
    ):
        r = train(body)
        assert r.status_code == 422 and r.json()["field"] == field, (body, r.text)
    r = train({"name": "x", "campaign_ids": [999999]})
    assert r.status_code == 404 and r.json()["field"] == "campaign_ids[0]"
    draft = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=operator).json()
    r = train({"name": "x", "campaign_ids": [draft["id"]]})
    assert r.status_code == 409 and r.json()["field"] == "campaign_ids[0]" and "not finished" in r.json()["message"]
    with session_scope() as s:  # a campaign that ended before any run completed (cancelled at once)
        s.get(Campaign, draft["id"]).status = "cancelled"  # type: ignore[union-attr]
    r = train({"name": "x", "campaign_ids": [draft["id"]]})
    assert r.status_code == 422 and r.json()["field"] == "campaign_ids[0]" and "no completed fault" in r.text
    r = client.post("/api/v1/diagnosers/999999/evaluate", json={"campaign_id": draft["id"]}, headers=operator)
    assert r.status_code == 404 and r.json()["field"] == "diagnoser_id"
    r = client.post("/api/v1/diagnosers/1/evaluate", json={"campaign_id": -1}, headers=operator)
    assert r.status_code == 422 and r.json()["field"] == "campaign_id"
    r = client.post("/api/v1/diagnosers/upload", params={"name": "x"}, content=b"x" * (65 << 20), headers=operator)
    assert r.status_code == 413 and r.json()["field"] == "body"
    assert client.get("/api/v1/diagnosers", params={"limit": 201}, headers=operator).status_code == 422
    assert not [m for m in dispatched.sent if isinstance(m, JobMessage)]  # nothing refused was queued


def test_the_pipeline_judges_with_the_diagnoser_it_is_given() -> None:
    """The worker passes the default through `run_pipeline(diagnoser=)`; the judgement names it."""
    from sim_worker.campaign.expand import expand_campaign
    from sim_worker.campaign.load import campaign_from_data

    plan = expand_campaign(campaign_from_data({**TRAIN_SPEC, "faults": [{"id": "servo.stuck"}]}))
    fault = next(p for p in plan if p.fault is not None)
    shipped = default_diagnoser()
    renamed = Diagnoser(calibration=shipped.calibration, classifier=shipped.classifier, name="renamed")
    record = run_pipeline(fault.run, diagnoser=lambda: renamed)
    assert record.analysis is not None and record.analysis.diagnosis is not None, record.analysis
    assert record.analysis.diagnosis.diagnoser == "renamed"
    assert run_pipeline(fault.run).analysis.diagnosis.diagnoser == shipped.name  # type: ignore[union-attr]
