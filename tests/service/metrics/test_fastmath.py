"""Accuracy of the fast-math functions (brdfdiff.infra.fastmath) against numpy."""

import numpy as np
from numba import njit

from brdfdiff.infra.fastmath import atan2_fast, atan2_vec, sincos, sincos_vec

RNG = np.random.default_rng(12)
# documented bounds (module docstring): absolute error
SINCOS_BOUND = 1e-13  # |x| <= 1e4, both variants (measured 2e-14)
ATAN2_FAST_BOUND = 1e-14  # reduction to tan(pi/12), degree 21 (measured 3e-15)
ATAN2_VEC_BOUND = 1e-11  # reduction to tan(pi/8), degree 23: truncation (measured 9e-12)


@njit(cache=True)
def _eval(x, y):
    out = np.empty((6, x.shape[0]))
    for k in range(x.shape[0]):
        out[0, k], out[1, k] = sincos(x[k])
        out[2, k], out[3, k] = sincos_vec(x[k])
        out[4, k] = atan2_fast(y[k], x[k])
        out[5, k] = atan2_vec(y[k], x[k])
    return out


def _ulp_err(got, want):
    return np.max(np.abs(got - want) / np.spacing(np.maximum(np.abs(want), 1e-300)))


def test_sincos_and_atan2_against_numpy_dense():
    x = np.concatenate([np.linspace(-2 * np.pi, 2 * np.pi, 200001), RNG.uniform(-1e4, 1e4, 200000),
                        [0.0, -0.0, np.pi, -np.pi / 2, np.pi / 4]])
    y = np.concatenate([RNG.normal(size=x.size - 5), [0.0, 1.0, 0.0, -1.0, 1.0]])
    s, c, sv, cv, a, av = _eval(x, y)
    for got, want in ((s, np.sin(x)), (c, np.cos(x)), (sv, np.sin(x)), (cv, np.cos(x))):
        assert np.abs(got - want).max() < SINCOS_BOUND
    want = np.arctan2(y, x)
    assert np.abs(a - want).max() < ATAN2_FAST_BOUND
    assert np.abs(av - want).max() < ATAN2_VEC_BOUND
    # away from 0, atan2_fast is accurate to a few ulp
    far = np.abs(want) > 0.1
    assert _ulp_err(a[far], want[far]) < 64


def test_atan2_special_cases():
    x = np.array([0.0, 1.0, -1.0, 0.0, 0.0, -1.0])
    y = np.array([0.0, 0.0, 0.0, 1.0, -1.0, 1e-300])
    _, _, _, _, a, av = _eval(x, y)
    want = np.arctan2(y, x)
    np.testing.assert_allclose(a, want, atol=1e-15)
    np.testing.assert_allclose(av, want, atol=1e-15)
