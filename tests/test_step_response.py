"""Step-response metrics on signals whose figures are known in closed form."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sim_worker.analysis.step_response import REFERENCE_STEP, step_metrics


def second_order(t: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), underdamped, exact."""
    wd = wn * math.sqrt(1.0 - zeta**2)
    phi = math.acos(zeta)
    return 1.0 - np.exp(-zeta * wn * t) / math.sqrt(1.0 - zeta**2) * np.sin(wd * t + phi)


def exact_settling(zeta: float, wn: float, band: float) -> float:
    """Last time |y - 1| = band, found by root finding on the closed form (not on samples)."""
    wd = wn * math.sqrt(1.0 - zeta**2)

    def dev(t: float) -> float:
        return abs(float(second_order(np.array([t]), zeta, wn)[0]) - 1.0) - band

    # the envelope bounds |y - 1|: after t_env the response is inside the band for good
    t_env = -math.log(band * math.sqrt(1.0 - zeta**2)) / (zeta * wn)
    # scan backwards from t_env over fine steps for the last crossing of the band
    ts = np.linspace(0.0, t_env, 200_001)
    d = np.abs(second_order(ts, zeta, wn) - 1.0) - band
    idx = np.nonzero((d[:-1] > 0) & (d[1:] <= 0))[0]
    assert idx.size, "no band crossing found"
    i = int(idx[-1])
    assert wd > 0
    return float(brentq(dev, ts[i], ts[i + 1], xtol=1e-12))


@pytest.mark.parametrize(("zeta", "wn"), [(0.42, 0.12), (0.3, 1.0), (0.6, 2.5)])
def test_second_order_overshoot_and_settling(zeta: float, wn: float) -> None:
    dt = 1e-3 / wn  # fine sampling relative to the dynamics
    t_step = 5.0
    t_end = t_step + 12.0 / (zeta * wn)
    t = np.arange(0.0, t_end, dt)
    y0, y1 = 150.0, 400.0
    u = second_order(np.clip(t - t_step, 0.0, None), zeta, wn)
    y = y0 + (y1 - y0) * u

    m = step_metrics(t_s=t, y=y, y0=y0, y_final_cmd=y1, t_step_s=t_step)

    overshoot_exact = 100.0 * math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))
    assert m.overshoot_pct == pytest.approx(overshoot_exact, rel=1e-5)
    peak_time_exact = math.pi / (wn * math.sqrt(1.0 - zeta**2))
    assert m.peak_time_s == pytest.approx(peak_time_exact, abs=2 * dt)

    ts_exact = exact_settling(zeta, wn, 0.02)
    assert m.settling_time_s is not None
    assert m.settling_time_s == pytest.approx(ts_exact, abs=2 * dt)
    # the textbook approximation 4 / (zeta wn) holds to within the envelope's slack
    assert m.settling_time_s == pytest.approx(4.0 / (zeta * wn), rel=0.3)
    t_env = -math.log(0.02 * math.sqrt(1.0 - zeta**2)) / (zeta * wn)
    assert m.settling_time_s <= t_env + dt

    assert abs(m.steady_state_error) < 1e-3 * (y1 - y0)
    assert m.rise_time_s is not None and 0 < m.rise_time_s < peak_time_exact


def test_first_order_exact_figures() -> None:
    tau = 4.0
    dt = 1e-3
    t = np.arange(0.0, 60.0, dt)
    t_step = 2.0
    u = 1.0 - np.exp(-np.clip(t - t_step, 0.0, None) / tau)
    y0, y1 = 10.0, -30.0  # a step down: definitions are symmetric
    y = y0 + (y1 - y0) * u
    m = step_metrics(t_s=t, y=y, y0=y0, y_final_cmd=y1, t_step_s=t_step)
    assert m.overshoot_pct == 0.0
    assert m.peak_time_s is None
    assert m.settling_time_s == pytest.approx(tau * math.log(50.0), abs=2 * dt)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), abs=2 * dt)
    assert abs(m.steady_state_error) < 1e-4


def test_steady_state_error_and_unsettled() -> None:
    t = np.linspace(0.0, 100.0, 10_001)
    y = np.where(t >= 10.0, 0.9, 0.0)  # stalls at 90 % of a unit step
    m = step_metrics(t_s=t, y=y, y0=0.0, y_final_cmd=1.0, t_step_s=10.0)
    assert m.steady_state_error == pytest.approx(0.1)
    assert m.settling_time_s is None  # never inside the 2 % band
    assert m.overshoot_pct == 0.0


def test_bad_inputs() -> None:
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValueError):
        step_metrics(t_s=t, y=t, y0=1.0, y_final_cmd=1.0, t_step_s=0.0)
    with pytest.raises(ValueError):
        step_metrics(t_s=t, y=t[:-1], y0=0.0, y_final_cmd=1.0, t_step_s=0.0)


def test_reference_figures() -> None:
    assert REFERENCE_STEP == {"overshoot_pct": 23.15, "settling_time_s": 55.382, "steady_state_error": 0.0}
