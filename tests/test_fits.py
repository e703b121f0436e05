"""The BLAS-free fits of the analysis (sim_worker/diagnosis/fits.py) give what numpy's and scipy's give, to rounding."""

import numpy as np
import pytest
from scipy import stats

from sim_worker.diagnosis import fits


def test_line_fit_is_linregress() -> None:
    rng = np.random.default_rng(3)
    x = np.linspace(70.0, 90.0, 1000)
    y = 4.0 + 0.25 * x + rng.normal(0.0, 0.3, x.size)
    ours, ref = fits.line_fit(x, y), stats.linregress(x, y)
    for a, b in (
        (ours.slope, ref.slope),
        (ours.intercept, ref.intercept),
        (ours.stderr, ref.stderr),
        (ours.r, ref.rvalue),
    ):
        assert a == pytest.approx(b, rel=1e-10)
    flat = fits.line_fit(np.full(5, 2.0), np.arange(5.0))
    assert np.isnan(flat.slope) and flat.r == 0.0


def test_correlation_is_corrcoef() -> None:
    rng = np.random.default_rng(4)
    a = rng.normal(size=500)
    b = 0.6 * a + rng.normal(size=500)
    assert fits.correlation(a, b) == pytest.approx(np.corrcoef(a, b)[0, 1], rel=1e-12)
    assert fits.correlation(a, np.ones(500)) == 0.0


def test_least_squares_is_lstsq_also_for_nearly_collinear_columns() -> None:
    rng = np.random.default_rng(5)
    # the actuator fit's shape: pos[k], cmd[k-1], cmd[k], the two commands almost equal
    cmd = np.cumsum(rng.normal(0.0, 1e-3, 5000))
    pos = np.zeros_like(cmd)
    for k in range(1, cmd.size):
        pos[k] = 0.7 * pos[k - 1] + 0.1 * cmd[k - 1] + 0.2 * cmd[k]
    a = np.column_stack((pos[1:-1], cmd[:-2], cmd[1:-1]))
    y = pos[2:] + rng.normal(0.0, 1e-7, a.shape[0])
    ours, (ref, *_) = fits.least_squares(a, y), np.linalg.lstsq(a, y, rcond=None)
    np.testing.assert_allclose(ours, ref, rtol=1e-7)
    np.testing.assert_allclose(fits.combine(a, ours), a @ ours, rtol=1e-12, atol=1e-15)
    # a repeated column adds nothing: coefficient 0, the fit the same
    twice = np.column_stack((a[:, 0], a[:, 0], np.ones(a.shape[0])))
    coef = fits.least_squares(twice, y)
    assert coef[1] == 0.0
    ref2, *_ = np.linalg.lstsq(twice, y, rcond=None)
    np.testing.assert_allclose(fits.combine(twice, coef), twice @ ref2, rtol=1e-9, atol=1e-12)
