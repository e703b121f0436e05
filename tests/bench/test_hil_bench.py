"""HIL bench figures: the reference campaign flown by the virtual flight computer over TCP against the
in-process flight computer (same outcome class for every run), its wall time, and real-time pacing jitter.

Printed (and the outcome equivalence asserted) by `make bench` / `make test`.
"""

import time
from pathlib import Path

import pytest

from sim_worker.analysis.assess import assess_run
from sim_worker.campaign.expand import expand_campaign
from sim_worker.campaign.load import load_campaign
from sim_worker.engine.run import run_flight
from sim_worker.hil.bench import BenchSpec, run_bench_campaign, spawn_virtual_fc
from sim_worker.hil.px4 import Px4SimServer
from sim_worker.specs.mission import BUILTIN_MISSIONS
from sim_worker.specs.run import ExecutionSpec, RunSpec

pytestmark = pytest.mark.bench
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_reference_campaign_same_outcomes_over_hil(tmp_path) -> None:
    campaign = load_campaign(EXAMPLES / "reference.yaml")
    bench = BenchSpec.model_validate(
        {
            "name": "ci",
            "link": {"endpoint": "tcp:127.0.0.1:0"},
            "execution": ExecutionSpec().model_dump(),  # the in-process default: 150 Hz FDM, 50 Hz FC
            "mavlink_out": [],
        }
    )
    t0 = time.perf_counter()
    doc = run_bench_campaign(campaign, bench, out_dir=tmp_path, spawn_fcc=True)
    hil_wall = time.perf_counter() - t0
    hil = {r["id"]: r["outcome"] for r in doc["runs"]}
    # the same runs with the built-in flight computer in process
    t0 = time.perf_counter()
    planned = sorted(expand_campaign(campaign), key=lambda r: not r.is_baseline)
    results, ref = {}, {}
    for pr in planned:
        res = run_flight(pr.run)
        results[pr.id] = res
        base = results.get(pr.baseline_id) if pr.baseline_id else None
        ref[pr.id] = assess_run(run=res, baseline=base, mission=pr.run.mission)[0].value
    ref_wall = time.perf_counter() - t0
    diff = {k: (ref[k], hil.get(k)) for k in ref if ref[k] != hil.get(k)}
    print(
        f"\n[bench hil] reference campaign, {len(ref)} runs, virtual FC over TCP lockstep at 50 Hz:"
        f" {hil_wall:.1f} s wall (in-process, one core: {ref_wall:.1f} s);"
        f" outcome classes equal for {len(ref) - len(diff)}/{len(ref)} runs {diff or ''}"
    )
    assert not diff


@pytest.mark.parametrize("how", ["builtin", "hil"])
def test_realtime_pacing_jitter(how: str) -> None:
    mission = BUILTIN_MISSIONS["short"].model_copy(update={"max_duration_s": 20.0})
    ex = ExecutionSpec(fdm_rate_hz=250.0, fc_rate_hz=250.0, record_rate_hz=50.0, pacing="realtime")
    spec = RunSpec(id=f"paced-{how}", mission=mission, execution=ex)
    if how == "builtin":
        res = run_flight(spec)
    else:
        srv = Px4SimServer("tcp:127.0.0.1:0", connect_timeout_s=20.0)
        proc = spawn_virtual_fc(srv.port)
        try:
            res = run_flight(spec, link=srv.link(spec))
        finally:
            proc.kill()
            proc.wait()
            srv.close()
    x = res.extra
    print(
        f"\n[bench hil] paced 250 Hz, {res.end_time_s:.0f} s, {how}: jitter p50 {x['jitter_p50_s'] * 1e6:.0f} µs,"
        f" p99 {x['jitter_p99_s'] * 1e6:.0f} µs, max {x['jitter_max_s'] * 1e3:.2f} ms,"
        f" overruns {x['overruns']:.0f}/{round(res.end_time_s * 250)} ticks, wall {res.wall_time_s:.1f} s"
    )
    assert res.end_reason == "timeout"
    assert res.wall_time_s >= res.end_time_s - 0.1  # paced: never ahead of the wall clock
