"""Model validation: two records (runs or flights) aligned, then compared channel by channel (docs/flights.md §4).

Alignment: by a named event in both (e.g. the `level` phase) or by the lag that maximises the
cross-correlation of one channel. Metrics per channel over the overlap, x = A (reference), y = B:

- RMSE = sqrt(mean((x - y)^2)); max abs error; Pearson correlation r;
- Theil's inequality coefficient U = sqrt(mean((x-y)^2)) / (sqrt(mean(x^2)) + sqrt(mean(y^2))), 0 for a perfect
  match, 1 for the worst (Theil 1966, *Applied Economic Forecasting*; used for flight-simulation model
  validation e.g. Jategaonkar, *Flight Vehicle System Identification*, 2nd ed., 2015, ch. 12).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict
from scipy.signal import correlate

from sim_worker.specs.results import Event

DEFAULT_CHANNELS: tuple[str, ...] = (
    "imu_roll_rad",
    "imu_pitch_rad",
    "imu_p_radps",
    "imu_q_radps",
    "imu_r_radps",
    "imu_az_mps2",
    "baro_alt_m",
    "air_diff_pressure_pa",
    "gps_vn_mps",
    "gps_ve_mps",
)
MAX_LAG_S = 60.0


class ChannelMetrics(BaseModel):
    """One channel's agreement."""

    model_config = ConfigDict(extra="forbid")
    channel: str
    n: int
    rmse: float
    max_abs_error: float
    correlation: float | None  # None when either side is constant
    theil_u: float | None  # None when both sides are zero throughout


class Comparison(BaseModel):
    """Two records compared."""

    model_config = ConfigDict(extra="forbid")
    a: str
    b: str
    alignment: Literal["event", "xcorr", "none"]
    lag_s: float  # B's time = A's time + lag_s
    overlap_s: float
    rate_hz: float
    channels: list[ChannelMetrics]


def channel_metrics(name: str, x: np.ndarray, y: np.ndarray) -> ChannelMetrics:
    """RMSE, max abs error, Pearson r and Theil's U of y against x (same length, NaNs dropped)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size == 0:
        raise ValueError(f"{name}: no overlapping samples")
    e = x - y
    rmse = math.sqrt(float(np.mean(e * e)))
    den = math.sqrt(float(np.mean(x * x))) + math.sqrt(float(np.mean(y * y)))
    sx, sy = float(np.std(x)), float(np.std(y))
    r = float(np.mean((x - x.mean()) * (y - y.mean())) / (sx * sy)) if sx > 0 and sy > 0 else None
    return ChannelMetrics(
        channel=name,
        n=int(x.size),
        rmse=rmse,
        max_abs_error=float(np.max(np.abs(e))),
        correlation=None if r is None else max(-1.0, min(1.0, r)),
        theil_u=rmse / den if den > 0 else None,
    )


def xcorr_lag(
    t_a: np.ndarray, a: np.ndarray, t_b: np.ndarray, b: np.ndarray, *, rate_hz: float, max_lag_s: float
) -> float:
    """The lag (s) of b behind a that maximises their normalised cross-correlation (b(t + lag) ~ a(t))."""
    dt = 1.0 / rate_hz
    ga = np.arange(t_a[0], t_a[-1] + dt / 2, dt)
    gb = np.arange(t_b[0], t_b[-1] + dt / 2, dt)
    xa = np.interp(ga, t_a, a)
    xb = np.interp(gb, t_b, b)
    na, nb = xa.size, xb.size
    # Pearson correlation of the overlapping parts at every shift (sums over the overlap from cumulative sums)
    # index k <-> b shifted by (k - (na - 1)) samples; by FFT when that is faster (a long flight: O(n log n))
    sab = correlate(xb, xa, mode="full", method="auto")
    shifts = np.arange(sab.size) - (na - 1)
    ca, ca2 = np.concatenate(([0.0], np.cumsum(xa))), np.concatenate(([0.0], np.cumsum(xa * xa)))
    cb, cb2 = np.concatenate(([0.0], np.cumsum(xb))), np.concatenate(([0.0], np.cumsum(xb * xb)))
    a0 = np.maximum(0, -shifts)  # overlap: a[a0:a1] with b[a0 + s : a1 + s]
    a1 = np.minimum(na, nb - shifts)
    n = np.maximum(a1 - a0, 0)
    b0, b1 = a0 + shifts, a1 + shifts
    sa, sa2 = ca[a1] - ca[a0], ca2[a1] - ca2[a0]
    sb, sb2 = cb[np.clip(b1, 0, nb)] - cb[np.clip(b0, 0, nb)], cb2[np.clip(b1, 0, nb)] - cb2[np.clip(b0, 0, nb)]
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = sab - sa * sb / n
        var = (sa2 - sa * sa / n) * (sb2 - sb * sb / n)
        r = cov / np.sqrt(var)
    lag_s = shifts * dt + (gb[0] - ga[0])
    keep = (np.abs(lag_s) <= max_lag_s) & (n >= 0.5 * min(na, nb)) & np.isfinite(r)
    if not np.any(keep):
        raise ValueError("no lag within the search window leaves half of the shorter record overlapping")
    score = np.where(keep, r, -np.inf)
    return float(lag_s[int(np.argmax(score))])


def _event_time(events: Sequence[Event], spec: str) -> float:
    kind, _, name = spec.partition(":") if ":" in spec else ("phase", "", spec)
    for e in events:
        if e.kind == kind and e.name == name:
            return float(e.t_s)
    raise ValueError(f"no {kind} event {name!r} to align on")


def compare(
    a_cols: Mapping[str, np.ndarray],
    b_cols: Mapping[str, np.ndarray],
    *,
    a_name: str = "A",
    b_name: str = "B",
    a_events: Sequence[Event] = (),
    b_events: Sequence[Event] = (),
    channels: Sequence[str] | None = None,
    align_event: str | None = None,
    align_channel: str | None = None,
    max_lag_s: float = MAX_LAG_S,
    rate_hz: float | None = None,
    window_s: tuple[float, float] | None = None,
) -> Comparison:
    """Align B onto A (event, cross-correlation or none) and compare the shared channels on A's time base."""
    ta = np.asarray(a_cols["t_s"], dtype=np.float64)
    tb = np.asarray(b_cols["t_s"], dtype=np.float64)
    how: Literal["event", "xcorr", "none"]
    rate = rate_hz or (1.0 / float(np.median(np.diff(ta))) if ta.size > 1 else 50.0)
    if align_event is not None:
        lag, how = _event_time(b_events, align_event) - _event_time(a_events, align_event), "event"
    elif align_channel is not None:
        for cols, who in ((a_cols, a_name), (b_cols, b_name)):
            if align_channel not in cols:
                raise ValueError(f"{who} has no channel {align_channel} to align on")
        lag = xcorr_lag(ta, a_cols[align_channel], tb, b_cols[align_channel], rate_hz=rate, max_lag_s=max_lag_s)
        how = "xcorr"
    else:
        lag, how = 0.0, "none"
    names = [c for c in (channels or DEFAULT_CHANNELS) if c in a_cols and c in b_cols]
    if not names:
        raise ValueError("the two records share none of the channels to compare")
    lo, hi = max(ta[0], tb[0] - lag), min(ta[-1], tb[-1] - lag)
    if window_s is not None:
        lo, hi = max(lo, window_s[0]), min(hi, window_s[1])
    sel = (ta >= lo - 1e-9) & (ta <= hi + 1e-9)
    if np.count_nonzero(sel) < 2:
        raise ValueError("the aligned records do not overlap")
    t = ta[sel]
    metrics = []
    for n in names:
        x = np.asarray(a_cols[n], dtype=np.float64)[sel]
        y = np.interp(t + lag, tb, np.asarray(b_cols[n], dtype=np.float64))
        if n == "imu_yaw_rad":  # headings: compare the wrapped difference
            y = x - np.remainder(x - y + math.pi, 2 * math.pi) + math.pi
        metrics.append(channel_metrics(n, x, y))
    return Comparison(
        a=a_name, b=b_name, alignment=how, lag_s=lag, overlap_s=float(t[-1] - t[0]), rate_hz=rate, channels=metrics
    )
