"""Benches: the YAML spec, and a campaign flown run by run on a virtual bench (uavsim fcc spawned)."""

import json
from pathlib import Path

import pytest
from pymavlink import mavutil

from sim_worker.campaign.load import load_campaign
from sim_worker.hil.bench import BenchSpec, load_bench, run_bench_campaign

pytestmark = pytest.mark.timeout(300)
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize("name", ["hil-virtual.yaml", "hil-pixhawk.yaml", "hil-ardupilot.yaml"])
def test_example_benches_load(name: str) -> None:
    b = load_bench(EXAMPLES / name)
    assert b.queue == f"hil.{b.name}"
    assert b.execution.fc_rate_hz >= 250.0  # HIL_SENSOR at >= 250 Hz


def test_bench_spec_rejects_bad_input() -> None:
    with pytest.raises(ValueError):
        BenchSpec(name="Bad Name")
    with pytest.raises(ValueError):
        BenchSpec.model_validate({"name": "b", "link": {"endpoint": "com3"}})
    with pytest.raises(ValueError):
        BenchSpec.model_validate({"name": "b", "link": {"link_timeout_s": 5.0}})  # must end a run within 1 s


def test_smoke_campaign_on_a_virtual_bench(tmp_path) -> None:
    bench = BenchSpec.model_validate(
        {
            "name": "ci",
            "link": {"endpoint": "tcp:127.0.0.1:0"},
            "execution": {"fdm_rate_hz": 150, "fc_rate_hz": 50, "record_rate_hz": 50},
            "mavlink_out": [],
        }
    )
    campaign = load_campaign(EXAMPLES / "smoke.yaml")
    doc = run_bench_campaign(campaign, bench, out_dir=tmp_path, spawn_fcc=True)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["n_runs"] == doc["n_runs"] == 4
    assert all(r["error"] is None for r in summary["runs"]), [r["error"] for r in summary["runs"]]
    assert {r["outcome"] for r in summary["runs"]} <= {"nominal", "degraded", "mission_failed", "lost_control"}
    for r in summary["bench"]["runs"]:
        tlog = tmp_path / r["tlog"]
        assert (tmp_path / "runs" / f"{r['id']}.parquet").exists()
        log = mavutil.mavlink_connection(str(tlog), dialect="common")
        kinds = set()
        for _ in range(200):
            m = log.recv_match()
            if m is None:
                break
            kinds.add(m.get_type())
        assert {"HIL_SENSOR", "HIL_ACTUATOR_CONTROLS", "ATTITUDE"} <= kinds
