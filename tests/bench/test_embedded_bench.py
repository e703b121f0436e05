"""The embedded default (`uavsim serve` on SQLite, its local worker pool) against the CLI on the same cores.

The same campaign (the smoke campaign x 5 repetitions: 20 short-mission runs) is flown by `uavsim campaign run`
with 2 workers, then by the platform as `make run` starts it, with `--workers 2`: once with kombu's default
broker polling (1 s, what main had) and once with the platform's default (`UAVSIM_BROKER_POLL_INTERVAL_S`).
Printed as runs/s and as the platform's share of the CLI's runs/s (issue target: >= 80 %); not asserted.
"""

import time
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest
from support.serve import Service

from backend.core.config import Settings
from sim_worker.campaign.expand import expand_campaign
from sim_worker.campaign.load import load_campaign
from sim_worker.campaign.runner import run_campaign
from sim_worker.specs.common import Outcome

pytestmark = pytest.mark.bench
ROOT = Path(__file__).resolve().parents[2]
REPETITIONS = 5


def _span_s(c: dict[str, Any]) -> float:
    return (datetime.fromisoformat(c["finished_at"]) - datetime.fromisoformat(c["started_at"])).total_seconds()


def _platform_runs_per_s(tmp: Path, spec: dict[str, Any], n_runs: int, poll_s: float) -> float:
    tmp.mkdir()
    svc = Service("sqlite", tmp, serve_args=("--workers", "2"), env={"UAVSIM_BROKER_POLL_INTERVAL_S": str(poll_s)})
    try:
        # warm-up: both pool processes import the engine and fly once before the timed campaign
        warm = svc.http.post(
            "/api/v1/campaigns",
            json={**spec, "name": "warm", "repetitions": 1},
            params={"start": "true"},
            headers=svc.admin,
        )
        assert warm.status_code == 201, warm.text
        svc.wait_campaign(warm.json()["id"])
        r = svc.http.post("/api/v1/campaigns", json=spec, params={"start": "true"}, headers=svc.admin)
        assert r.status_code == 201, r.text
        c = svc.wait_campaign(r.json()["id"], timeout=600)
        assert c["status"] == "completed", c
        assert c["n_runs"] == n_runs
        return n_runs / _span_s(c)
    finally:
        svc.close()


def test_embedded_default_against_the_cli(tmp_path: Path) -> None:
    spec_model = load_campaign(ROOT / "examples" / "smoke.yaml").model_copy(update={"repetitions": REPETITIONS})
    n_runs = len(expand_campaign(spec_model))
    run_campaign(
        spec=spec_model, out_dir=tmp_path / "warm", workers=2, progress=False, planned=expand_campaign(spec_model)[:2]
    )
    t0 = time.perf_counter()
    report = run_campaign(spec=spec_model, out_dir=tmp_path / "cli", workers=2, progress=False)
    cli = n_runs / (time.perf_counter() - t0)
    assert not [r for r in report.runs if r.outcome == Outcome.error]

    spec = spec_model.model_dump(mode="json", exclude_none=True)
    default_poll = Settings.model_fields["BROKER_POLL_INTERVAL_S"].default
    main_poll = _platform_runs_per_s(tmp_path / "p1", spec, n_runs, 1.0)
    now = _platform_runs_per_s(tmp_path / "p2", spec, n_runs, default_poll)
    print(
        f"\n[bench] embedded default vs CLI, {n_runs} short-mission runs on 2 workers: CLI {cli:.2f} runs/s; "
        f"platform with 1 s broker polling (main) {main_poll:.2f} runs/s = {main_poll / cli:.0%} of the CLI; "
        f"with {default_poll} s polling (default) {now:.2f} runs/s = {now / cli:.0%} of the CLI "
        f"(target >= 80 %); speed-up {now / main_poll:.2f}x"
    )
