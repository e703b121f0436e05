"""Causal, chunkable signal primitives (docs/diagnosis.md §2).

Each primitive is a small object with state, called on consecutive chunks of samples: feeding a log in one
chunk (offline analysis) or in many (the online detector in the worker) gives the same values, up to float
rounding. Everything looks only backwards: the value at sample k uses samples <= k. Window sums come from a
cumulative sum over the carried tail plus the chunk; first-order filters are `scipy.signal.lfilter` with carried state.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter


class LowPass:
    """First-order causal low-pass y_k = a y_{k-1} + (1 - a) x_k, a = exp(-dt / tau)."""

    __slots__ = ("_a", "_zi")

    def __init__(self, *, tau_s: float, dt_s: float, x0: float | None = None) -> None:
        self._a = math.exp(-dt_s / tau_s)
        self._zi: np.ndarray | None = None if x0 is None else np.array([self._a * x0])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if x.size == 0:
            return np.asarray(x, dtype=np.float64)
        if self._zi is None:
            self._zi = np.array([self._a * float(x[0])])  # start settled on the first sample
        y, self._zi = lfilter([1.0 - self._a], [1.0, -self._a], x, zi=self._zi)
        return np.asarray(y, dtype=np.float64)


class SettlingLowPass:
    """A first-order low-pass that starts as a running mean: the first n samples are averaged, then the
    exponential filter (tau = n dt) takes over. A learnt quantity (wind, an offset) is right after n samples
    instead of creeping up from an arbitrary start."""

    __slots__ = ("_a", "_n", "_seen", "_sum", "_y")

    def __init__(self, *, tau_s: float, dt_s: float) -> None:
        self._n = max(1, round(tau_s / dt_s))
        self._a = math.exp(-dt_s / tau_s)
        self._seen = 0
        self._sum = 0.0
        self._y = 0.0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        out = np.empty(x.size)
        head = max(0, min(x.size, self._n - self._seen))
        if head:
            c = self._sum + np.cumsum(x[:head])
            out[:head] = c / np.arange(self._seen + 1, self._seen + head + 1)
            self._sum = float(c[-1])
            self._seen += head
            self._y = float(out[head - 1])
        if head < x.size:
            y, _ = lfilter([1.0 - self._a], [1.0, -self._a], x[head:], zi=[self._a * self._y])
            out[head:] = y
            self._y = float(y[-1])
            self._seen += x.size - head
        return out


class Learnt:
    """A slowly learnt value (wind, a sensor offset) from the samples where it can be measured.

    Between measurements the last one is held; the estimate starts at the first measurement (a running mean,
    then a low-pass of time constant tau_s). `__call__` returns the estimate *before* each sample (what the
    past says), NaN until the first measurement, so a step in the measured quantity shows fully in
    `measured - estimate` at the moment it happens.
    """

    __slots__ = ("_hold", "_lp", "_prev", "_started")

    def __init__(self, *, tau_s: float, dt_s: float) -> None:
        self._hold = HoldLast(fill=np.nan)
        self._lp = SettlingLowPass(tau_s=tau_s, dt_s=dt_s)
        self._prev = Previous(fill=float("nan"))
        self._started = False

    def __call__(self, x: np.ndarray, measured: np.ndarray) -> np.ndarray:
        held = self._hold(np.asarray(x, dtype=np.float64), measured)
        est = np.full(held.size, np.nan)
        start = 0
        if not self._started:
            idx = np.flatnonzero(measured)
            if idx.size == 0:
                return self._prev(est)
            start = int(idx[0])
            self._started = True
        est[start:] = self._lp(held[start:])
        return self._prev(est)


class Previous:
    """x delayed by one sample; the first output is `fill`, or the first sample itself when fill is None
    (so a difference with the previous sample starts at 0)."""

    __slots__ = ("_last",)

    def __init__(self, fill: float | None = None) -> None:
        self._last = fill

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if x.size == 0:
            return np.asarray(x, dtype=np.float64)
        out = np.empty(x.size, dtype=np.float64)
        out[0] = float(x[0]) if self._last is None else self._last
        out[1:] = x[:-1]
        self._last = float(x[-1])
        return out


class Delay:
    """x delayed by n samples (`fill` until there is a past)."""

    __slots__ = ("_n", "_tail")

    def __init__(self, n: int, fill: float = np.nan) -> None:
        self._n = max(0, int(n))
        self._tail = np.full(self._n, fill)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self._n == 0:
            return np.asarray(x, dtype=np.float64)
        ext = np.concatenate((self._tail, np.asarray(x, dtype=np.float64)))
        self._tail = ext[ext.size - self._n :]
        return ext[: x.size]


class WindowSum:
    """Sum of the last n samples (of the samples so far at the start)."""

    __slots__ = ("_n", "_tail")

    def __init__(self, n: int) -> None:
        self._n = max(1, int(n))
        self._tail = np.zeros(0)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        ext = np.concatenate((self._tail, np.asarray(x, dtype=np.float64)))
        c = np.cumsum(ext)
        out = c.copy()
        n = self._n
        if n < c.size:
            out[n:] -= c[:-n]
        self._tail = ext[-(n - 1) :] if n > 1 else np.zeros(0)
        return out[ext.size - x.size :]


class Count:
    """How many samples the last-n window holds (n once it is full)."""

    __slots__ = ("_n", "_seen")

    def __init__(self, n: int) -> None:
        self._n = n
        self._seen = 0

    def __call__(self, size: int) -> np.ndarray:
        out = np.minimum(np.arange(self._seen + 1, self._seen + size + 1), self._n).astype(np.float64)
        self._seen += size
        return out


class WindowMean:
    """Mean of the last n samples."""

    __slots__ = ("_count", "_sum")

    def __init__(self, n: int) -> None:
        self._sum = WindowSum(n)
        self._count = Count(n)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self._sum(x) / self._count(x.size)


class WindowStd:
    """Standard deviation of the last n samples."""

    __slots__ = ("_m1", "_m2")

    def __init__(self, n: int) -> None:
        self._m1 = WindowMean(n)
        self._m2 = WindowMean(n)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        m = self._m1(x)
        return np.sqrt(np.maximum(self._m2(x * x) - m * m, 0.0))


class WindowSlope:
    """Least-squares slope (per sample) of the last n samples; 0 until the window is full."""

    __slots__ = ("_k", "_n", "_skx", "_sx")

    def __init__(self, n: int) -> None:
        self._n = max(2, int(n))
        self._k = 0
        self._sx = WindowSum(self._n)
        self._skx = WindowSum(self._n)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        n = self._n
        # local index of each sample inside its window: k - (k_end - n + 1); the sums use absolute k
        k = np.arange(self._k, self._k + x.size, dtype=np.float64)
        self._k += x.size
        sx = self._sx(x)
        skx = self._skx(k * x)
        k_first = k - (n - 1)
        sk = n * (k_first + k) / 2.0
        skk_c = n * (n * n - 1) / 12.0  # sum of (k - mean k)^2 over a full window
        slope = (skx - sk * sx / n) / skk_c
        return np.where(k >= n - 1, slope, 0.0)


class HoldLast:
    """x where valid, else the last valid value (`fill` before the first)."""

    __slots__ = ("_last",)

    def __init__(self, fill: float = 0.0) -> None:
        self._last = fill

    def __call__(self, x: np.ndarray, valid: np.ndarray) -> np.ndarray:
        ext = np.concatenate(([self._last], x))
        ok = np.concatenate(([True], valid))
        idx = np.where(ok, np.arange(ext.size), 0)
        np.maximum.accumulate(idx, out=idx)
        out = ext[idx][1:].astype(np.float64)
        if out.size:
            self._last = float(out[-1])
        return out


class RunLength:
    """Length of the current run of True samples (0 where False)."""

    __slots__ = ("_run",)

    def __init__(self) -> None:
        self._run = 0

    def __call__(self, mask: np.ndarray) -> np.ndarray:
        m = mask.astype(np.int64)
        c = np.cumsum(m)
        # the cumulative count at the last False sample, carried forward
        reset = np.where(m == 0, c, 0)
        np.maximum.accumulate(reset, out=reset)
        out = c - reset
        first_false = np.flatnonzero(m == 0)
        upto = first_false[0] if first_false.size else m.size
        out[:upto] += self._run
        if out.size:
            self._run = int(out[-1])
        return out


def wrap_pi(x: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (x + np.pi) % (2.0 * np.pi) - np.pi
