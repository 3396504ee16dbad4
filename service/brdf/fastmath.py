"""Vectorisable elementary functions for the numba kernels.

``math.sin``/``math.cos`` compile to scalar libm calls that LLVM cannot vectorise (no SVML here),
and they dominate the cost of evaluating a BRDF from angles. :func:`sincos` is a branch-free
polynomial version that vectorises; its absolute error is below 1e-13 for ``|x| < 1e5``
(checked against ``numpy.sin``/``numpy.cos`` in the tests), far below the float32 output
precision.

Method: Cody-Waite reduction ``x = k pi/2 + r`` with ``|r| <= pi/4`` (``pi/2`` split into
three parts), Taylor polynomials of degree 13 (sin) and 14 (cos) on ``r``, quadrant selection
from ``k mod 4``. See J.-M. Muller, *Elementary Functions*, 3rd ed., 2016, ch. 11.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["sincos", "atan2"]

_TWO_OVER_PI = 2.0 / math.pi
_PIO2_1 = 1.5707963267341256      # first 33 bits of pi/2
_PIO2_2 = 6.077100506506192e-11   # next 33 bits
_PIO2_3 = 2.0222662487959506e-21  # remainder


@njit(fastmath=True, cache=True, inline="always", error_model="numpy")
def sincos(x):
    """Return ``(sin(x), cos(x))`` for a float64 ``x`` (radians), vectorisable.

    Parameters
    ----------
    x : float
        Angle in radians; accurate to about 1e-13 absolute for ``|x| < 1e5``.

    Returns
    -------
    tuple of float
        ``sin(x)``, ``cos(x)``.
    """
    kf = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - kf * _PIO2_1) - kf * _PIO2_2) - kf * _PIO2_3
    r2 = r * r
    s = r * (1.0 + r2 * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (
        1.0 / 362880.0 + r2 * (-1.0 / 39916800.0 + r2 * (1.0 / 6227020800.0)))))))
    c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 * (
        1.0 / 40320.0 + r2 * (-1.0 / 3628800.0 + r2 * (1.0 / 479001600.0 + r2 * (
            -1.0 / 87178291200.0)))))))
    q = kf - 4.0 * math.floor(kf * 0.25)  # quadrant 0..3
    q2 = math.floor(q * 0.5)  # 1 for quadrants 2, 3
    q1 = q - 2.0 * q2  # 1 for quadrants 1, 3
    # branch-free quadrant selection (arithmetic blends; keeps the loop vectorisable):
    # sin = [s, c, -s, -c][q], cos = [c, -s, -c, s][q]
    sin_x = (1.0 - 2.0 * q2) * (s + q1 * (c - s))
    cos_x = (1.0 - 2.0 * q2) * (1.0 - 2.0 * q1) * (c + q1 * (s - c))
    return sin_x, cos_x


_TAN_PI_8 = 0.41421356237309503


@njit(fastmath=True, cache=True, inline="always", error_model="numpy")
def atan2(y, x):
    """Return ``atan2(y, x)`` in ``(-pi, pi]`` (float64), vectorisable.

    Octant reduction to ``t = min(|x|,|y|)/max(|x|,|y|)`` in ``[0, 1]``, then
    ``atan(t) = pi/4 + atan((t-1)/(t+1))`` for ``t > tan(pi/8)``, then the odd Taylor series
    up to degree 23 on ``|u| <= tan(pi/8)`` (truncation error < 1e-11). ``atan2(0, 0) = 0``.
    """
    ax = abs(x)
    ay = abs(y)
    mx = max(ax, ay)
    mn = min(ax, ay)
    t = mn / max(mx, 1e-300)
    big = t > _TAN_PI_8
    u = (t - 1.0) / (t + 1.0) if big else t
    u2 = u * u
    p = u * (1.0 + u2 * (-1.0 / 3.0 + u2 * (1.0 / 5.0 + u2 * (-1.0 / 7.0 + u2 * (
        1.0 / 9.0 + u2 * (-1.0 / 11.0 + u2 * (1.0 / 13.0 + u2 * (-1.0 / 15.0 + u2 * (
            1.0 / 17.0 + u2 * (-1.0 / 19.0 + u2 * (1.0 / 21.0 + u2 * (-1.0 / 23.0))))))))))))
    a = p + (0.25 * math.pi if big else 0.0)
    a = 0.5 * math.pi - a if ay > ax else a
    a = math.pi - a if x < 0.0 else a
    return -a if y < 0.0 else a
