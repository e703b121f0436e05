"""Wall-clock timing for the benchmarks (a bench prints ratios of these, measured in the same run)."""

import time
from collections.abc import Callable
from typing import Any


def wall_times_s(fn: Callable[[], Any], *, repeat: int) -> list[float]:
    """The wall seconds of `repeat` calls of `fn`, in call order."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def bare_jsbsim_s(*, n_steps: int) -> float:
    """Wall seconds of `n_steps` bare JSBSim steps of the default aircraft and mission, constant commands: the
    baseline the engine and campaign benches divide by."""
    from sim_worker.engine.plant import Plant
    from sim_worker.specs.run import RunSpec

    spec = RunSpec(id="bare")
    plant = Plant(aircraft=spec.aircraft, mission=spec.mission, fdm_rate_hz=spec.execution.fdm_rate_hz)
    plant.write_commands([0.0, 0.0, 0.04, 0.04, 0.7])
    run = plant.fdm.run
    t0 = time.perf_counter()
    for _ in range(n_steps):
        run()
    return time.perf_counter() - t0
