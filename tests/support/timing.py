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
