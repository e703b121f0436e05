"""Line fits, small least squares and correlation without BLAS, so that an analysis gives the same bits on every
x86-64 processor (docs/architecture.md "Determinism").

numpy's dot products, `lstsq`, `polyfit`, `corrcoef` and scipy's `linregress` run on the kernels OpenBLAS picks for
the CPU (AVX-512, AVX2 or SSE), which sum in different orders: the last bits of a fit then depend on the machine.
Here every sum is numpy's own pairwise sum of element-wise products, the same code on every processor, and the
small systems are solved in plain Python floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sum(a * b))


@dataclass(frozen=True)
class LineFit:
    """y = intercept + slope x by least squares, with the slope's standard error and the correlation."""

    slope: float
    intercept: float
    stderr: float
    r: float


def line_fit(x: np.ndarray, y: np.ndarray) -> LineFit:
    """The least-squares line through (x, y), as scipy.stats.linregress defines its figures (at least 2 points)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n = x.size
    xm, ym = float(np.mean(x)), float(np.mean(y))
    dx, dy = x - xm, y - ym
    sxx, syy, sxy = _dot(dx, dx) / n, _dot(dy, dy) / n, _dot(dx, dy) / n
    if sxx == 0.0:
        return LineFit(slope=math.nan, intercept=math.nan, stderr=math.nan, r=0.0)
    slope = sxy / sxx
    r = 0.0 if syy == 0.0 else max(-1.0, min(1.0, sxy / math.sqrt(sxx * syy)))
    stderr = math.sqrt((1.0 - r * r) * syy / sxx / (n - 2)) if n > 2 else 0.0
    return LineFit(slope=slope, intercept=ym - slope * xm, stderr=stderr, r=r)


def correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's correlation of two equally long series (0 when either is constant)."""
    da = np.asarray(a, dtype=np.float64) - float(np.mean(a))
    db = np.asarray(b, dtype=np.float64) - float(np.mean(b))
    saa, sbb = _dot(da, da), _dot(db, db)
    if saa == 0.0 or sbb == 0.0:
        return 0.0
    return max(-1.0, min(1.0, _dot(da, db) / math.sqrt(saa * sbb)))


def least_squares(a: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The x minimising |a x - y| for a tall matrix of a few columns, by modified Gram-Schmidt on [a | y] (as
    stable as QR for least squares); a column that adds nothing new (rank deficient) gets coefficient 0."""
    cols = [np.asarray(a[:, j], dtype=np.float64).copy() for j in range(a.shape[1])]
    rhs = np.asarray(y, dtype=np.float64).copy()
    k = len(cols)
    r = [[0.0] * k for _ in range(k)]
    qty = [0.0] * k
    scale = max((math.sqrt(_dot(c, c)) for c in cols), default=0.0)
    for j in range(k):
        norm = math.sqrt(_dot(cols[j], cols[j]))
        if norm <= 1e-12 * scale or norm == 0.0:
            cols[j][:] = 0.0  # dependent on the columns before it
            continue
        q = cols[j] / norm
        r[j][j] = norm
        for m in range(j + 1, k):
            r[j][m] = _dot(q, cols[m])
            cols[m] = cols[m] - r[j][m] * q
        qty[j] = _dot(q, rhs)
        rhs = rhs - qty[j] * q
    coef = [0.0] * k
    for j in reversed(range(k)):
        if r[j][j] == 0.0:
            continue
        coef[j] = (qty[j] - sum(r[j][m] * coef[m] for m in range(j + 1, k))) / r[j][j]
    return np.array(coef)


def combine(a: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """a @ coef as a sum of scaled columns (no BLAS)."""
    out = np.zeros(a.shape[0])
    for j in range(a.shape[1]):
        out = out + a[:, j] * float(coef[j])
    return out
