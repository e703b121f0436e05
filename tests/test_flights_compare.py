"""Validation metrics and alignment against analytic values (docs/flights.md §4)."""

import math

import numpy as np
import pytest

from sim_worker.flights.compare import channel_metrics, compare
from sim_worker.specs.results import Event, EventKind


def _signal(t: np.ndarray) -> np.ndarray:
    return np.sin(0.7 * t) + 0.4 * np.sin(2.3 * t + 1.0) + 0.2 * np.exp(-(((t - 13.0) / 2.0) ** 2))


def test_identical_records_agree_perfectly() -> None:
    t = np.arange(0, 30, 0.02)
    cols = {"t_s": t, "imu_roll_rad": _signal(t), "imu_pitch_rad": 0.1 * _signal(t + 3)}
    c = compare(cols, cols)
    for m in c.channels:
        assert m.rmse == 0.0 and m.max_abs_error == 0.0 and m.theil_u == 0.0
        assert m.correlation == pytest.approx(1.0, abs=1e-12)


def test_a_known_offset_and_scale_give_the_analytic_metrics() -> None:
    x = np.sin(np.linspace(0.0, 2.0 * math.pi * 10, 10_000, endpoint=False))  # mean 0, mean(x^2) = 1/2
    off = channel_metrics("c", x, x + 0.3)
    assert off.rmse == pytest.approx(0.3, rel=1e-12) and off.max_abs_error == pytest.approx(0.3, rel=1e-12)
    assert off.correlation == pytest.approx(1.0, abs=1e-12)
    # U = 0.3 / (sqrt(1/2) + sqrt(1/2 + 0.09))
    assert off.theil_u == pytest.approx(0.3 / (math.sqrt(0.5) + math.sqrt(0.59)), rel=1e-9)
    k = 1.5
    sc = channel_metrics("c", x, k * x)
    assert sc.rmse == pytest.approx(0.5 * math.sqrt(0.5), rel=1e-9)
    assert sc.theil_u == pytest.approx(0.5 / (1 + k), rel=1e-9)  # |1-k| / (1+k)
    inv = channel_metrics("c", x, -x)
    assert inv.theil_u == pytest.approx(1.0, rel=1e-12) and inv.correlation == pytest.approx(-1.0, abs=1e-12)
    assert channel_metrics("c", np.ones(5), np.ones(5)).correlation is None


def test_a_shifted_copy_is_found_by_cross_correlation_and_matches_after_it() -> None:
    t = np.arange(0, 60, 0.02)
    lag = 3.74
    a = {"t_s": t, "imu_roll_rad": _signal(t)}
    b = {"t_s": t, "imu_roll_rad": _signal(t - lag)}  # B lags A by 3.74 s
    c = compare(a, b, align_channel="imu_roll_rad")
    assert c.alignment == "xcorr" and c.lag_s == pytest.approx(lag, abs=0.011)
    assert c.channels[0].rmse < 1e-2 and c.channels[0].theil_u < 1e-2
    unaligned = compare(a, b)
    assert unaligned.channels[0].rmse > 10 * c.channels[0].rmse


def test_alignment_on_a_named_event() -> None:
    t = np.arange(0, 40, 0.02)
    a = {"t_s": t, "imu_pitch_rad": _signal(t)}
    b = {"t_s": t, "imu_pitch_rad": _signal(t - 5.0)}
    ea = [Event(t_s=2.0, kind=EventKind.phase, name="level")]
    eb = [Event(t_s=7.0, kind=EventKind.phase, name="level")]
    c = compare(a, b, a_events=ea, b_events=eb, align_event="level")
    assert c.alignment == "event" and c.lag_s == 5.0
    assert c.channels[0].max_abs_error < 1e-9
    with pytest.raises(ValueError, match="no phase event 'glide'"):
        compare(a, b, a_events=ea, b_events=eb, align_event="glide")
