"""Elementary functions that give the same bits on every x86-64 processor (docs/architecture.md "Determinism across
processors").

On a processor with AVX-512, numpy computes arctan2, exp, log, log10, log1p, power and a few more with its SVML
kernels, which round differently from the C library that it uses elsewhere (and that Python's `math` uses), even
for one number. The analysis calls these instead: the C library's functions, element by element.
"""

import math

import numpy as np
from numpy.typing import ArrayLike

_ATAN2 = np.frompyfunc(math.atan2, 2, 1)
_POW = np.frompyfunc(math.pow, 2, 1)


def atan2(y: ArrayLike, x: ArrayLike) -> np.ndarray:
    """np.arctan2 by the C library."""
    return np.asarray(_ATAN2(y, x), dtype=np.float64)


def power(base: ArrayLike, exponent: float) -> np.ndarray:
    """np.power of a positive base by the C library."""
    return np.asarray(_POW(base, exponent), dtype=np.float64)


def log10(v: float) -> float:
    """np.log10 of one number: -inf at 0, nan below."""
    return math.log10(v) if v > 0 else (-math.inf if v == 0 else math.nan)


def log1p(v: float) -> float:
    """np.log1p of one number: -inf at -1, nan below."""
    return math.log1p(v) if v > -1 else (-math.inf if v == -1 else math.nan)
