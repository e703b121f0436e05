"""Real-time pacing of the loop, with its jitter and overruns measured."""

import time

import numpy as np


class Pacer:
    """Sleeps until each tick's wall-clock deadline; records how late every tick was."""

    def __init__(self, *, period_s: float) -> None:
        self.period_s = period_s
        self.t0 = time.perf_counter()
        self.lateness_s: list[float] = []
        self.overruns = 0

    def wait(self, sim_t_s: float) -> None:
        """Block until wall time catches up with simulated time `sim_t_s`."""
        deadline = self.t0 + sim_t_s
        now = time.perf_counter()
        if now > deadline:
            late = now - deadline
            if late > self.period_s:
                self.overruns += 1
            self.lateness_s.append(late)
            return
        # sleep most of the way, then spin the last half millisecond for accuracy
        if deadline - now > 0.001:
            time.sleep(deadline - now - 0.0005)
        while time.perf_counter() < deadline:
            pass
        self.lateness_s.append(time.perf_counter() - deadline)

    def stats(self) -> dict[str, float]:
        """Jitter p50/p99/max (s) and overrun count."""
        if not self.lateness_s:
            return {"jitter_p50_s": 0.0, "jitter_p99_s": 0.0, "jitter_max_s": 0.0, "overruns": 0.0}
        a = np.asarray(self.lateness_s)
        return {
            "jitter_p50_s": float(np.percentile(a, 50)),
            "jitter_p99_s": float(np.percentile(a, 99)),
            "jitter_max_s": float(a.max()),
            "overruns": float(self.overruns),
        }
