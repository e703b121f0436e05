"""How far fault-free flight stays from the flight computer's attitude cross-check limits (docs/domain.md §7.4).

Many seeds, both built-in missions, steady winds: every run must fly without a detection, and the worst
|residual| / limit of each check is printed as the margin left for what the unit tests do not fly
(turbulence). Long, so here and not in the unit tests (`make bench`).
"""

from concurrent.futures import ProcessPoolExecutor

import pytest

from sim_worker.engine.flight_computer_link import builtin_link
from sim_worker.engine.run import run_flight
from sim_worker.specs.mission import BUILTIN_MISSIONS
from sim_worker.specs.results import EventKind
from sim_worker.specs.run import RunSpec

pytestmark = pytest.mark.bench
SEEDS = 12
WINDS = [(0.0, 0.0), (8.0, -8.0), (-12.0, 5.0)]


def _peaks(args: tuple[str, int, tuple[float, float]]) -> tuple[dict[str, float], list[str]]:
    mission, seed, (wn, we) = args
    windy = BUILTIN_MISSIONS[mission].model_copy(update={"wind_north_mps": wn, "wind_east_mps": we})
    spec = RunSpec(mission=windy, seed=seed)
    link = builtin_link(spec=spec, fc_rate_hz=spec.execution.fc_rate_hz)
    run = run_flight(spec, link=link)
    trips = [e.name for e in run.events if e.kind in (EventKind.detection, EventKind.mode)]
    return dict(link.fc.attitude_check.peaks), trips


def test_fault_free_flight_stays_far_from_the_divergence_limits() -> None:
    jobs = [(m, s, WINDS[s % len(WINDS)]) for m in BUILTIN_MISSIONS for s in range(SEEDS)]
    with ProcessPoolExecutor(2) as pool:
        results = list(pool.map(_peaks, jobs))
    tripped = [(j, t) for j, (_, t) in zip(jobs, results, strict=True) if t]
    worst = {k: max(p[k] for p, _ in results) for k in results[0][0]}
    print(
        f"\n[bench divergence] {len(jobs)} fault-free runs ({len(BUILTIN_MISSIONS)} missions x {SEEDS} seeds, winds"
        f" up to 13 m/s): worst |residual| / limit: "
        + ", ".join(f"{k} {v:.2f} (margin {1 / v:.1f}x)" for k, v in worst.items())
    )
    assert not tripped, tripped
    assert max(worst.values()) < 0.5
