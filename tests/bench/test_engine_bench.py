"""Speed of the run engine: real-time factor of a full mission, and its cost over bare JSBSim stepping.

Both are measured in the same run, on the same aircraft, for the same simulated time, so the ratio holds on
a noisy shared machine where absolute times do not. The compiled engine (docs/architecture.md "Compiled engine")
is measured in this process, its Python source (`UAVSIM_PURE_PYTHON=1`) in a fresh one, back to back. Printed,
not asserted (`make bench` / `make test`).
"""

import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

import pytest
from support.timing import bare_jsbsim_s

from sim_worker import compiled
from sim_worker.engine.run import run_flight
from sim_worker.specs.run import RunSpec

pytestmark = pytest.mark.bench
REPEATS = 3


def measure() -> dict[str, float]:
    """Median end-to-end and bare-JSBSim wall times of the reference mission, and its simulated length."""
    spec = RunSpec(id="bench")
    run_flight(spec)  # warm-up: imports, trim cache
    e2e, bare, sim = [], [], []
    for _ in range(REPEATS):
        r = run_flight(spec)
        assert r.end_reason == "impact"
        e2e.append(r.wall_time_s)
        sim.append(r.end_time_s)
        bare.append(bare_jsbsim_s(n_steps=round(r.end_time_s * spec.execution.fdm_rate_hz)))
    assert len(set(sim)) == 1  # same mission, same length: deterministic
    return {"e2e_s": statistics.median(e2e), "bare_s": statistics.median(bare), "sim_s": sim[0]}


def _measure_source() -> dict[str, float]:
    """`measure()` in a fresh process flying the engine's Python source."""
    tests = str(Path(__file__).parents[1])  # `support`, as pytest's pythonpath gives it
    path = os.pathsep.join([tests, os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, compiled.PURE_ENV: "1", "PYTHONPATH": path}
    code = "import json, test_engine_bench as b; print(json.dumps(b.measure()))"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=Path(__file__).parent, env=env, capture_output=True, text=True, check=True
    )
    result: dict[str, float] = json.loads(out.stdout.splitlines()[-1])
    return result


def test_full_mission_real_time_factor_and_cost_over_bare_jsbsim() -> None:
    spec = RunSpec(id="bench")
    m = measure()
    source = _measure_source()
    sim_s, e2e_s, bare_s = m["sim_s"], m["e2e_s"], m["bare_s"]
    assert source["sim_s"] == sim_s
    engine = "compiled" if compiled.active() else f"Python source ({compiled.REASON})"
    print(
        f"\n[bench engine] full reference mission: {sim_s:.1f} s simulated at {spec.execution.fdm_rate_hz:g} Hz FDM"
        f"\n  end-to-end (engine + sensors + faults + flight computer + recording), {engine}: {e2e_s * 1e3:.0f} ms"
        f" -> {sim_s / e2e_s:.0f}x real time"
        f"\n  bare JSBSim stepping, same aircraft and simulated time: {bare_s * 1e3:.0f} ms"
        f" -> {sim_s / bare_s:.0f}x real time"
        f"\n  cost ratio end-to-end / bare JSBSim: {e2e_s / bare_s:.2f}x"
        f"\n  the engine's Python source, fresh process: {source['e2e_s'] * 1e3:.0f} ms end-to-end,"
        f" {source['bare_s'] * 1e3:.0f} ms bare -> {source['e2e_s'] / source['bare_s']:.2f}x;"
        f" compiled / source {e2e_s / source['e2e_s']:.2f}"
    )
