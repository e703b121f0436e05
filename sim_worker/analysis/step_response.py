"""Step-response figures of merit (docs/domain.md §2, model credibility: longitudinal step on commanded altitude).

Definitions, for a step of the command from `y0` to `y_final_cmd` at `t_step_s` (Δ = y_final_cmd - y0):

- **overshoot_pct**: the largest excursion past the final command, in the direction of the step, after the
  step, as a percentage of |Δ|: ``100 * max(0, max_t sign(Δ) * (y(t) - y_final_cmd)) / |Δ|``.
- **settling_time_s**: time from the step until the response enters the band
  ``|y - y_final_cmd| <= settle_band * |Δ|`` for the last time and stays in it to the end of the record
  (linear interpolation of the band crossing between samples). ``None`` if the last sample is outside the
  band (never settled within the record).
- **steady_state_error**: ``y_final_cmd - mean(y)`` over the last 5 % of the post-step record (at least
  one sample), in the units of `y` (signed: positive when the response falls short in the up direction).
- **rise_time_s**: time from the first 10 % crossing to the first 90 % crossing of Δ (interpolated);
  ``None`` if the response never reaches 90 %.

Only samples at or after `t_step_s` are used. The reference bench's figures are in `REFERENCE_STEP`.
"""

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

REFERENCE_STEP: dict[str, float] = {
    "overshoot_pct": 23.15,
    "settling_time_s": 55.382,
    "steady_state_error": 0.0,
}
"""What the reference bench reported: 250 s run, 1 ms sample time (docs/domain.md §2)."""

STEADY_STATE_FRACTION = 0.05


@dataclass(frozen=True)
class StepMetrics:
    """Figures of merit of one step response (see the module docstring for the definitions)."""

    overshoot_pct: float
    settling_time_s: float | None
    steady_state_error: float
    rise_time_s: float | None
    peak_time_s: float | None = None  # time from the step to the peak past the command (None: no overshoot)

    def as_dict(self) -> dict[str, float | None]:
        """Plain dict, for JSON."""
        return asdict(self)


def _first_crossing(t: np.ndarray, e: np.ndarray, level: float) -> float | None:
    """First time the normalised response e (0 -> 1) reaches `level`, interpolated; None if never."""
    above = np.nonzero(e >= level)[0]
    if above.size == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(t[0])
    e0, e1 = float(e[i - 1]), float(e[i])
    frac = (level - e0) / (e1 - e0) if e1 != e0 else 1.0
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def step_metrics(
    *,
    t_s: np.ndarray,
    y: np.ndarray,
    y0: float,
    y_final_cmd: float,
    t_step_s: float,
    settle_band: float = 0.02,
) -> StepMetrics:
    """Overshoot, settling time, steady-state error and rise time of a step response."""
    t_all = np.asarray(t_s, dtype=float)
    y_all = np.asarray(y, dtype=float)
    if t_all.shape != y_all.shape or t_all.ndim != 1:
        raise ValueError("t_s and y must be 1-D arrays of the same length")
    delta = float(y_final_cmd) - float(y0)
    if delta == 0.0:
        raise ValueError("y_final_cmd must differ from y0 (a step of zero size has no figures of merit)")
    if not settle_band > 0.0:
        raise ValueError("settle_band must be > 0")
    keep = t_all >= t_step_s
    t = t_all[keep]
    yy = y_all[keep]
    if t.size < 2:
        raise ValueError("fewer than two samples after the step")
    sign = 1.0 if delta > 0 else -1.0
    mag = abs(delta)

    # overshoot
    past = sign * (yy - y_final_cmd)
    i_peak = int(np.argmax(past))
    peak = float(past[i_peak])
    overshoot_pct = max(0.0, peak) / mag * 100.0
    peak_time = float(t[i_peak] - t_step_s) if peak > 0.0 else None

    # settling: last sample outside the band, then interpolate its crossing into the band
    err = np.abs(yy - y_final_cmd) / mag
    outside = np.nonzero(err > settle_band)[0]
    settling: float | None
    if outside.size == 0:
        settling = 0.0
    elif int(outside[-1]) == t.size - 1:
        settling = None
    else:
        j = int(outside[-1])
        e0, e1 = float(err[j]), float(err[j + 1])
        frac = (e0 - settle_band) / (e0 - e1) if e0 != e1 else 1.0
        settling = float(t[j] + frac * (t[j + 1] - t[j]) - t_step_s)

    # steady state
    n_ss = max(1, round(STEADY_STATE_FRACTION * t.size))
    sse = float(y_final_cmd - float(np.mean(yy[-n_ss:])))

    # rise time 10 % -> 90 %
    e_norm = (yy - y0) / delta
    t10 = _first_crossing(t, e_norm, 0.1)
    t90 = _first_crossing(t, e_norm, 0.9)
    rise = None if t10 is None or t90 is None else t90 - t10

    return StepMetrics(
        overshoot_pct=overshoot_pct,
        settling_time_s=settling,
        steady_state_error=sse,
        rise_time_s=rise,
        peak_time_s=peak_time,
    )


def step_metrics_from(result: Any) -> StepMetrics:
    """Figures of merit from what a step-response run returns.

    Accepts a StepMetrics (returned as is), or a mapping/object carrying `t_s`, `y`, `y0`, `y_final_cmd`,
    `t_step_s` (and optionally `settle_band`): the arguments of `step_metrics`.
    """
    if isinstance(result, StepMetrics):
        return result
    names = ("t_s", "y", "y0", "y_final_cmd", "t_step_s", "settle_band")

    def get(name: str) -> Any:
        if isinstance(result, Mapping):
            return result.get(name)
        return getattr(result, name, None)

    kwargs = {n: get(n) for n in names if get(n) is not None}
    missing = [n for n in names[:5] if n not in kwargs]
    if missing:
        raise ValueError(f"step-response result lacks {', '.join(missing)}")
    return step_metrics(**kwargs)
