"""Speed of the run engine: real-time factor of a full mission, and its cost over bare JSBSim stepping.

Both are measured in the same run, on the same aircraft, for the same simulated time, so the ratio holds on
a noisy shared machine where absolute times do not. Printed, not asserted (`make bench` / `make test`).
"""

import statistics
import time

import pytest

from sim_worker.engine.plant import Plant
from sim_worker.engine.run import run_flight
from sim_worker.specs.run import RunSpec

pytestmark = pytest.mark.bench
REPEATS = 3


def _bare_jsbsim_s(spec: RunSpec, sim_s: float) -> float:
    """Wall time of stepping the same aircraft for `sim_s` with constant commands, nothing else."""
    plant = Plant(aircraft=spec.aircraft, mission=spec.mission, fdm_rate_hz=spec.execution.fdm_rate_hz)
    plant.write_commands([0.0, 0.0, 0.04, 0.04, 0.7])
    run = plant.fdm.run
    n = round(sim_s * spec.execution.fdm_rate_hz)
    t0 = time.perf_counter()
    for _ in range(n):
        run()
    return time.perf_counter() - t0


def test_full_mission_real_time_factor_and_cost_over_bare_jsbsim() -> None:
    spec = RunSpec(id="bench")
    run_flight(spec)  # warm-up: imports, trim cache
    e2e, bare, sim = [], [], []
    for _ in range(REPEATS):
        r = run_flight(spec)
        assert r.end_reason == "impact"
        e2e.append(r.wall_time_s)
        sim.append(r.end_time_s)
        bare.append(_bare_jsbsim_s(spec, r.end_time_s))
    sim_s = sim[0]
    e2e_s, bare_s = statistics.median(e2e), statistics.median(bare)
    print(
        f"\n[bench engine] full reference mission: {sim_s:.1f} s simulated at {spec.execution.fdm_rate_hz:g} Hz FDM"
        f"\n  end-to-end (engine + sensors + faults + flight computer + recording): {e2e_s * 1e3:.0f} ms"
        f" -> {sim_s / e2e_s:.0f}x real time"
        f"\n  bare JSBSim stepping, same aircraft and simulated time: {bare_s * 1e3:.0f} ms"
        f" -> {sim_s / bare_s:.0f}x real time"
        f"\n  cost ratio end-to-end / bare JSBSim: {e2e_s / bare_s:.2f}x"
    )
    assert len(set(sim)) == 1  # same mission, same length: deterministic
