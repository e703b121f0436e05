"""Speed of the damage analysis, as ratios against the run engine measured in the same process.

- offline: the whole judgement of a finished run (observables, residual streams, detection, features, rules,
  classifier, trend, impact) against flying that run;
- online: the detector fed the engine's rows in the chunks the engine pushes (docs/diagnosis.md §3.1),
  against the same run's engine time.
Printed, not asserted (`make bench` / `make test`): absolute times on a shared machine mean little.
"""

import statistics
import time

import pytest

from sim_worker.diagnosis.judge import diagnose
from sim_worker.diagnosis.observables import from_run
from sim_worker.diagnosis.online import CHUNK_S, OnlineMonitor
from sim_worker.diagnosis.shipped import default_diagnoser
from sim_worker.engine.run import run_flight
from sim_worker.faults.catalog import resolve_fault
from sim_worker.specs.faults import FaultSpec, Onset
from sim_worker.specs.run import RunSpec

pytestmark = pytest.mark.bench
REPEATS = 5


def test_offline_analysis_and_online_detector_against_the_engine() -> None:
    dg = default_diagnoser()
    fault = resolve_fault(FaultSpec(id="servo.damage", channels=["left_ruddervator"], onset=Onset(phase="level")))
    spec = RunSpec(id="bench", faults=[fault])
    run = run_flight(spec)
    engine_s = statistics.median(run_flight(spec).wall_time_s for _ in range(REPEATS))
    obs = from_run(run)
    diagnose(obs, dg)  # warm-up
    offline = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        dx = diagnose(from_run(run), dg)
        offline.append(time.perf_counter() - t0)
    assert dx.detected and dx.mode == "servo.damage"
    chunk = round(CHUNK_S * spec.execution.record_rate_hz)
    online = []
    for _ in range(REPEATS):
        monitor = OnlineMonitor(spec=spec, diagnoser=dg)
        found = None
        t0 = time.perf_counter()
        for start in range(0, run.n_samples, chunk):
            ev = monitor.push({k: v[start : start + chunk] for k, v in run.columns.items()})
            found = found or ev
        online.append(time.perf_counter() - t0)
    assert found is not None and found.t_s == dx.detection_time_s
    off_s, on_s = statistics.median(offline), statistics.median(online)
    per_300 = off_s * 300.0 / run.end_time_s
    print(
        f"\n[bench diagnosis] reference mission with servo damage, {run.end_time_s:.0f} s simulated, "
        f"{run.n_samples} rows"
        f"\n  engine (flying the run): {engine_s * 1e3:.0f} ms"
        f"\n  offline judgement: {off_s * 1e3:.1f} ms ({per_300 * 1e3:.1f} ms per 300 s of flight)"
        f" = {off_s / engine_s:.1%} of the engine time"
        f"\n  online detector in {CHUNK_S:g} s chunks: {on_s * 1e3:.1f} ms = {on_s / engine_s:.1%} of the engine time"
    )
