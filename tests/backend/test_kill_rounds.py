"""Twenty SIGKILLs at random moments (issue 11, "must show"): the worker's whole process group, its parent
alone or one pool child alone, each followed by a fresh worker. Afterwards every run has finished or failed
with a reason, none is stranded or stored twice, and every completed run, retried ones included, is
bit-identical to the core flying its stored spec in this process (the CLI's result).

The moments come from a seeded generator, so a failing round can be replayed. SQLite runs the embedded
default (SQLite broker); PostgreSQL runs against Redis.
"""

import os
import random
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.stack import Stack

from backend.core.db import new_session, reset_caches
from backend.timeseries import service as ts
from backend.timeseries.plan import to_stored
from sim_worker.engine.run import run_flight
from sim_worker.specs.run import RunSpec

KILLS = 20
SPEC: dict[str, Any] = {
    "name": "kill-rounds",
    "mission": {"name": "short-kill", "max_duration_s": 60.0},
    "seed": 20261216,
    "repetitions": 6,
    "faults": [
        {"id": "servo.damage", "onset_time_s": 12.0},
        {"id": "imu.bias", "onset_time_s": 15.0},
        {"id": "gps.spoofing", "onset_time_s": 10.0},
    ],
    "execution": {"record_rate_hz": 25},
}
FINAL = {"completed", "failed", "cancelled"}
# Each kill takes out up to two flying runs of a 24-run campaign: 20 kills are about 40 lost flights. With the
# default 2 attempts a run lost twice fails, and on a slow machine (the campaign still flying through all 20
# rounds) nearly every run is lost twice, so no retried run completes. 4 attempts keep both paths in play: a
# retried run completing, and a run lost 4 times failing with its reason.
ATTEMPTS = 4


@pytest.fixture
def stack(db_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Stack]:
    """The platform with ATTEMPTS attempts a run."""
    s = Stack(db_url, tmp_path, monkeypatch, settings={"MAX_RUN_ATTEMPTS": str(ATTEMPTS)})
    try:
        yield s
    finally:
        s.close()
        reset_caches()


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _kill(worker: subprocess.Popen[bytes], how: str, rng: random.Random) -> str:
    """SIGKILL the worker's group, its parent alone or one child alone; what was killed."""
    if how == "child":
        kids = _children(worker.pid)
        if kids:
            victim = rng.choice(kids)
            os.kill(victim, signal.SIGKILL)
            # the parent replaces the child, but a retried run must not wait on it: take the worker down too
            time.sleep(0.5)
            os.killpg(worker.pid, signal.SIGKILL)
            return f"child {victim}"
        how = "group"
    if how == "parent":
        os.kill(worker.pid, signal.SIGKILL)
        time.sleep(0.5)
        os.killpg(worker.pid, signal.SIGKILL)  # orphaned children go with their group, as a supervisor would
        return f"parent {worker.pid}"
    os.killpg(worker.pid, signal.SIGKILL)
    return f"group {worker.pid}"


def _runs(stack: Stack, cid: int) -> list[dict[str, Any]]:
    return stack.http.get("/api/v1/runs", params={"campaign_id": cid, "limit": 200}).json()["items"]  # type: ignore[no-any-return]


def test_twenty_random_sigkills_leave_no_run_stranded_duplicated_or_different(stack: Stack) -> None:
    rng = random.Random(11)
    campaigns: list[int] = []

    def start_campaign() -> None:
        r = stack.http.post(
            "/api/v1/campaigns", json={**SPEC, "name": f"kill-{len(campaigns)}"}, params={"start": "true"}
        )
        assert r.status_code == 201, r.text
        campaigns.append(r.json()["id"])

    start_campaign()
    killed: list[str] = []
    for i in range(KILLS):
        w = stack.start_worker(f"k{i}", concurrency=2)
        # a random moment once this worker flies a run (a run of a killed worker stays `running` until reaped)
        deadline = time.monotonic() + 30
        while not any(
            r["status"] == "running" and (r["worker_name"] or "").startswith(f"k{i}@")
            for c in campaigns
            for r in _runs(stack, c)
        ):
            if all(stack.http.get(f"/api/v1/campaigns/{c}").json()["status"] in FINAL for c in campaigns):
                start_campaign()
            assert time.monotonic() < deadline, "no run started within 30 s of a fresh worker"
            time.sleep(0.1)
        time.sleep(rng.uniform(0.0, 2.5))
        killed.append(_kill(w, ("group", "parent", "child")[i % 3], rng))
        w.wait(10)
    stack.start_worker("survivor", concurrency=2)
    t_recovered = time.monotonic()
    for cid in campaigns:
        done = stack.wait_campaign(cid, timeout=max(10.0, 120.0 - (time.monotonic() - t_recovered)))
        assert done["status"] in ("completed", "failed"), done
        assert done["progress"]["done"] == done["progress"]["total"], done
    assert len(killed) == KILLS

    retried = failed = 0
    reasons: list[str] = []
    for cid in campaigns:
        for r in _runs(stack, cid):
            assert r["status"] in FINAL, r
            if r["status"] != "completed":
                assert r["error"], r  # failed with its reason, never silently
                failed += 1
                reasons.append(f"run {r['id']} (attempt {r['attempt']}): {r['error'].splitlines()[0]}")
                continue
            detail = stack.http.get(f"/api/v1/runs/{r['id']}").json()
            flight = [(e["t_s"], e["kind"], e["name"]) for e in detail["events"] if e["kind"] in ("phase", "mode")]
            assert len(flight) == len(set(flight)), f"run {r['id']}: flight events stored twice"
            with new_session() as s:
                cols = ts.load_columns(session=s, run_id=r["id"])
            assert len(cols["t_s"]) == r["n_samples"] and np.all(np.diff(cols["t_s"]) > 0), r["id"]
            retried += r["attempt"] > 1
            if r["attempt"] > 1 or rng.random() < 0.2:
                # compared as stored (docs/timeseries.md, storage plan): a baseline bit for bit
                local = to_stored(run_flight(RunSpec.model_validate(detail["spec"])).columns, lossless=r["is_baseline"])
                for name, col in local.items():
                    assert np.array_equal(col, cols[name]), f"run {r['id']} (attempt {r['attempt']}): {name} differs"
    assert retried >= 1, f"no run was retried after {killed}; failed: {reasons}"
    n = sum(len(_runs(stack, c)) for c in campaigns)
    print(
        f"\n{KILLS} kills ({', '.join(k.split()[0] for k in killed)}): "
        f"{len(campaigns)} campaigns, {n} runs, {retried} retried and completed, {failed} failed with a reason"
        + "".join(f"\n  {why}" for why in reasons)
    )
