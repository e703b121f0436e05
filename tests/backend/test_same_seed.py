"""A seed is a promise whatever runs beside it: three service campaigns of one spec (the original and two
clones), flown by one worker pool while a real-time paced campaign shares it, give bit-identical runs with a
finite state, equal to the core flying the same run spec in this process (issue 11, item 3).

SQLite runs the embedded default (SQLite broker, live frames over HTTP); PostgreSQL runs against Redis.
"""

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.services import LIVE_SPEC
from test_worker_e2e import Stack

from backend.timeseries.plan import to_stored
from sim_worker.analysis.integrity import STATE_COLUMNS

# the fault of the report (servo.damage) and two more, on a short mission; the onsets are absolute
SPEC: dict[str, Any] = {
    "name": "same-seed",
    "mission": {"name": "short-climb", "max_duration_s": 20.0},
    "seed": 6569863346532939966 % 2**32,
    "faults": [
        {"id": "servo.damage", "onset_time_s": 6.0},
        {"id": "imu.bias", "onset_time_s": 8.0},
        {"id": "gps.spoofing", "onset_time_s": 5.0},
    ],
    "execution": {"record_rate_hz": 25},
}


@pytest.fixture
def pool(db_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Stack]:
    """API + one worker pool sharing the database and broker (test_worker_e2e.Stack)."""
    s = Stack(db_url, tmp_path, monkeypatch)
    try:
        yield s
    finally:
        s.close()
        from backend.core.db import reset_caches

        reset_caches()


def _runs(stack: Stack, cid: int) -> dict[str, dict[str, Any]]:
    items = stack.http.get("/api/v1/runs", params={"campaign_id": cid, "limit": 100}).json()["items"]
    return {r["key"]: r for r in items}


def _series(stack: Stack, run_id: int) -> dict[str, np.ndarray]:
    from backend.core.db import new_session
    from backend.timeseries import service as ts

    with new_session() as s:
        return ts.load_columns(session=s, run_id=run_id)


def _events(stack: Stack, run_id: int) -> list[tuple[float, str, str]]:
    run = stack.http.get(f"/api/v1/runs/{run_id}").json()
    return [(e["t_s"], e["kind"], e["name"]) for e in run["events"] if e["kind"] not in ("retry", "cancel")]


def test_same_spec_and_seed_give_the_same_runs_beside_a_paced_campaign(pool: Stack) -> None:
    stack = pool
    stack.start_worker("pool", concurrency=2)  # one pool, two processes: as `uavsim serve -j 2`
    first = stack.http.post("/api/v1/campaigns", json=SPEC, params={"start": "true"}).json()
    paced = stack.http.post(
        "/api/v1/campaigns",
        json={**LIVE_SPEC, "name": "paced-beside", "mission": {"name": "tiny", "max_duration_s": 12.0}},
        params={"start": "true"},
    ).json()
    clones = []
    for _ in range(2):
        c = stack.http.post(f"/api/v1/campaigns/{first['id']}/clone").json()
        assert stack.http.post(f"/api/v1/campaigns/{c['id']}/start").status_code == 200
        clones.append(c)
    for c in (first, paced, *clones):
        done = stack.wait_campaign(c["id"], timeout=300)
        assert done["status"] == "completed", done
    ref = _runs(stack, first["id"])
    assert len(ref) == 4 and all(r["status"] == "completed" for r in ref.values())
    workers = {r["worker_name"] for c in (first, *clones) for r in _runs(stack, c["id"]).values()}
    assert workers and all(w.startswith("pool@") for w in workers)
    ref_series = {k: _series(stack, r["id"]) for k, r in ref.items()}
    for k, cols in ref_series.items():
        for name in STATE_COLUMNS:
            assert np.isfinite(cols[name]).all(), f"{k}: {name} not finite"
        assert cols["battery_soc_norm"][0] == 1.0
    for c in clones:
        runs = _runs(stack, c["id"])
        assert set(runs) == set(ref)
        for key, r in runs.items():
            a, b = ref[key], r
            assert (a["seed"], a["outcome"], a["end_reason"]) == (b["seed"], b["outcome"], b["end_reason"]), key
            assert a["metrics"] == b["metrics"], key
            assert _events(stack, a["id"]) == _events(stack, b["id"]), key
            cols = _series(stack, b["id"])
            assert list(cols) == list(ref_series[key])
            for name, col in cols.items():
                assert np.array_equal(col, ref_series[key][name], equal_nan=False), f"{key}: {name} differs"
    # and the core, flying the stored run spec here, gives the same series (CLI = service)
    from sim_worker.engine.run import run_flight
    from sim_worker.specs.run import RunSpec

    damage = next(k for k in ref if "servo.damage" in k)
    spec = RunSpec.model_validate(stack.http.get(f"/api/v1/runs/{ref[damage]['id']}").json()["spec"])
    local = run_flight(spec)
    # as stored (docs/timeseries.md, storage plan); the baseline bit for bit
    for name, col in to_stored(local.columns).items():
        assert np.array_equal(col, ref_series[damage][name]), f"core vs service: {name} differs"
    base = next(k for k in ref if ref[k]["is_baseline"])
    spec = RunSpec.model_validate(stack.http.get(f"/api/v1/runs/{ref[base]['id']}").json()["spec"])
    for name, col in run_flight(spec).columns.items():
        assert np.array_equal(col.view(np.int64), ref_series[base][name].view(np.int64)), f"baseline: {name} differs"
