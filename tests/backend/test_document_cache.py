"""The campaign report's and diagnosis' JSON kept while the campaign's runs are unchanged (backend/campaigns/cache.py,
docs/deploy.md "Scale"), and the report's bounded cell lists, on SQLite and PostgreSQL."""

import json
from typing import Any

from support.services import SMALL_SPEC

from backend.campaigns import service as campaign_service
from backend.campaigns.cache import campaign_state, document_cache
from backend.campaigns.models import Campaign
from backend.core.db import session_scope, utcnow
from backend.core.lru import Lru
from backend.runs import service as run_service
from backend.runs.models import Run
from sim_worker.specs.common import Outcome
from sim_worker.specs.results import Metrics

SWEPT = {**SMALL_SPEC, "faults": [{"id": "servo.damage", "sweep": {"gain": [0.9, 0.3, 0.6]}}]}


def _create(client: Any, headers: dict[str, str]) -> tuple[int, list[dict[str, Any]]]:
    c = client.post("/api/v1/campaigns", json=SWEPT, headers=headers)
    assert c.status_code == 201, c.text
    runs = client.get("/api/v1/runs", params={"campaign_id": c.json()["id"]}, headers=headers).json()["items"]
    return c.json()["id"], [r for r in runs if not r["is_baseline"]]


def _judge(run_id: int, outcome: str, miss_m: float) -> None:
    """Finish a run as the worker's finish_run does: status, assessment, finished time."""
    with session_scope() as s:
        run = s.get(Run, run_id)
        assert run is not None
        run.status = "completed"
        run_service.set_assessment(run=run, outcome=Outcome(outcome), metrics=Metrics(miss_distance_m=miss_m))
        run.finished_at = utcnow()


def _built(cid: int, cell_runs: int = campaign_service.CELL_RUNS) -> Any:
    with session_scope() as s:
        c = s.get(Campaign, cid)
        assert c is not None
        return campaign_service.campaign_report(session=s, campaign=c, cell_runs=cell_runs).model_dump(mode="json")


def test_report_lists_the_first_runs_of_cells_and_baselines_and_counts_them_all(
    client: Any, operator: dict[str, str]
) -> None:
    cid, faulted = _create(client, operator)
    ids = sorted(r["id"] for r in faulted)
    _judge(ids[0], "degraded", 3.0)
    url = f"/api/v1/campaigns/{cid}/report"
    for cell_runs, listed in ((None, ids), (2, ids[:2]), (1, ids[:1]), (0, [])):
        params = {} if cell_runs is None else {"cell_runs": cell_runs}
        cell = client.get(url, params=params, headers=operator).json()["cells"]["servo.damage"]["level"]
        assert [r["run_id"] for r in cell["runs"]] == listed
        assert (cell["n_runs"], cell["n_done"], cell["outcomes"]) == (3, 1, {"degraded": 1})
        assert cell["figures"]["miss_distance_m"] == {"min": 3.0, "max": 3.0, "mean": 3.0}  # over all its runs
    for baseline_runs, listed in ((None, 1), (1, 1), (0, 0)):
        params = {} if baseline_runs is None else {"baseline_runs": baseline_runs}
        doc = client.get(url, params=params, headers=operator).json()
        assert (doc["n_baselines"], len(doc["baselines"])) == (1, listed)
    for field in ("cell_runs", "baseline_runs"):
        for bad in (-1, campaign_service.MAX_CELL_RUNS + 1, "x"):
            r = client.get(url, params={field: bad}, headers=operator)
            assert r.status_code == 422 and r.json()["field"] == field, r.text


def test_report_is_kept_until_a_run_changes_then_rebuilt(client: Any, operator: dict[str, str]) -> None:
    cid, faulted = _create(client, operator)
    a, b, c = sorted(r["id"] for r in faulted)
    url = f"/api/v1/campaigns/{cid}/report"
    cache = document_cache()

    def fetch() -> tuple[bytes, Any]:
        r = client.get(url, headers=operator)
        assert r.status_code == 200 and r.headers["content-type"] == "application/json"
        return r.content, r.json()

    first, doc = fetch()
    assert doc == _built(cid)
    hits = cache.hits
    again, _ = fetch()
    assert again == first and cache.hits == hits + 1  # served from the cache, the same bytes

    _judge(a, "degraded", 3.0)
    _judge(b, "nominal", 1.0)
    _, doc = fetch()
    assert doc == _built(cid) and doc["matrix"]["servo.damage"]["level"] == "degraded"
    # the two runs' outcomes swapped: the counts per status and outcome are as before, only the finished
    # times moved, and the report follows
    _judge(a, "nominal", 1.0)
    _judge(b, "degraded", 3.0)
    _, doc = fetch()
    assert doc == _built(cid)
    listed = doc["cells"]["servo.damage"]["level"]["runs"]
    assert {r["run_id"]: r["outcome"] for r in listed} == {a: "nominal", b: "degraded", c: None}
    # each cell_runs is its own document
    short = json.loads(client.get(url, params={"cell_runs": 1}, headers=operator).content)
    assert short == _built(cid, cell_runs=1) and fetch()[1] == _built(cid)


def test_every_run_transition_moves_the_campaign_state(client: Any, operator: dict[str, str]) -> None:
    """The cache's key moves with each change the workers, the reaper and cancel make (so none is missed)."""
    cid, faulted = _create(client, operator)
    a, b, c = sorted(r["id"] for r in faulted)
    seen: list[Any] = []

    def step(change: Any) -> None:
        with session_scope() as s:
            change(s)
        with session_scope() as s:
            campaign = s.get(Campaign, cid)
            assert campaign is not None
            state = campaign_state(session=s, campaign=campaign)
        assert state not in seen, f"state unchanged after step {len(seen)}"
        seen.append(state)

    def run(s: Any, rid: int) -> Run:
        r = s.get(Run, rid)
        assert r is not None
        return r

    step(lambda s: None)
    step(lambda s: run_service.mark_queued(session=s, run=run(s, a)))
    step(lambda s: run_service.mark_resent(session=s, run=run(s, a), reason="lost message"))
    step(lambda s: run_service.mark_running(run=run(s, a), worker_name="w1"))
    step(lambda s: run_service.mark_queued(session=s, run=run(s, a)))  # a lost running run given out again
    step(lambda s: run_service.mark_running(run=run(s, a), worker_name="w2"))
    step(lambda s: _judge(a, "degraded", 2.0))
    step(lambda s: run_service.mark_failed(session=s, run=run(s, b), reason="worker lost"))
    step(lambda s: run_service.mark_cancelled(session=s, run=run(s, c), reason="by test", now=utcnow()))
    step(lambda s: setattr(s.get(Campaign, cid), "status", "cancelled"))


def test_diagnosis_scores_are_kept_and_rebuilt(client: Any, operator: dict[str, str]) -> None:
    cid, faulted = _create(client, operator)
    url = f"/api/v1/campaigns/{cid}/diagnosis"
    cache = document_cache()
    first = client.get(url, headers=operator)
    assert first.status_code == 200 and first.json()["not_analysed"] == len(faulted) + 1
    hits = cache.hits
    assert client.get(url, headers=operator).content == first.content and cache.hits == hits + 1
    _judge(faulted[0]["id"], "degraded", 3.0)
    with session_scope() as s:
        expected = run_service.campaign_diagnosis(session=s, campaign_id=cid, campaign_name="small")
    assert client.get(url, headers=operator).json() == expected.model_dump(mode="json")


def test_lru_drops_the_least_recently_used_past_its_budget() -> None:
    cache = Lru[bytes](budget=10, weigh=len)
    cache.put(key="a", state=(1,), value=b"aaaa")
    cache.put(key="b", state=(1,), value=b"bbbb")
    assert cache.get(key="a", state=(1,)) == b"aaaa"  # a is now the most recently used
    cache.put(key="c", state=(1,), value=b"cccc")  # 12 bytes: b goes
    assert cache.get(key="b", state=(1,)) is None
    assert cache.get(key="a", state=(1,)) == b"aaaa" and cache.get(key="c", state=(1,)) == b"cccc"
    assert cache.get(key="a", state=(2,)) is None  # another state is another value
    cache.put(key="a", state=(2,), value=b"aa")  # replaces a's, counted once
    cache.put(key="d", state=(1,), value=b"dddd")
    got = [cache.get(key=k, state=s) for k, s in (("a", (2,)), ("c", (1,)), ("d", (1,)))]
    assert got == [b"aa", b"cccc", b"dddd"]
    cache.put(key="big", state=(1,), value=b"x" * 11)  # heavier than the budget: not kept, the rest stays
    assert cache.get(key="big", state=(1,)) is None and cache.get(key="d", state=(1,)) == b"dddd"
