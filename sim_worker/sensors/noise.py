"""Noise generation, done once per run in numpy and handed to the hot path as Python lists."""

import math

import numpy as np
from scipy.signal import lfilter


def gauss_markov(rng: np.random.Generator, n: int, *, dt_s: float, tau_s: float) -> np.ndarray:
    """Unit-variance, stationary first-order Gauss-Markov sequence of n samples."""
    phi = math.exp(-dt_s / tau_s)
    w = rng.standard_normal(n)
    x: np.ndarray = lfilter([math.sqrt(1.0 - phi * phi)], [1.0, -phi], w[1:], zi=[phi * w[0]])[0]
    return np.concatenate(([w[0]], x))


def white(rng: np.random.Generator, n: int, sigma: float) -> np.ndarray:
    """Zero-mean white Gaussian noise."""
    return sigma * rng.standard_normal(n)


def telegraph(rng: np.random.Generator, n: int, *, dt_s: float, dwell_s: float, spread: int) -> list[int]:
    """Integer offsets in [-spread, spread] that jump at random, mean dwell `dwell_s`; starts at 0."""
    if spread == 0:
        return [0] * n
    jumps = rng.random(n) < dt_s / dwell_s
    jumps[0] = False
    levels = rng.integers(-spread, spread + 1, size=n)
    levels[0] = 0
    idx = np.cumsum(jumps)
    out: list[int] = levels[np.flatnonzero(np.concatenate(([True], jumps[1:])))][idx].tolist()
    return out
