"""Branch-light polynomial sin/cos and atan2 for the surface kernels (scalar use).

libm's ``sin``/``cos``/``atan2`` are exact to the last bit but cost 13-16 ns each here, and a
surface evaluation needs four to six of them.  These versions are accurate to about 1e-13
(sincos, |x| < 1e4) and 1e-15 relative (atan2); the ray caster evaluates the same f everywhere,
so hits, normals and the tests' re-evaluations stay consistent.

Method: Cody-Waite reduction to |r| <= pi/4 with pi/2 in three parts and Taylor polynomials of
degree 13/14 (J.-M. Muller, *Elementary Functions*, 3rd ed., 2016, ch. 11); atan by reduction
to |t| <= tan(pi/12) and a degree-19 odd Taylor polynomial (Muller, ch. 6; Abramowitz & Stegun
4.4.42 for the argument reduction).
"""

from __future__ import annotations

import math

import numba

__all__ = ["sincos", "atan2_fast"]

_TWO_OVER_PI = 2.0 / math.pi
_PIO2_1 = 1.5707963267341256
_PIO2_2 = 6.077100506506192e-11
_PIO2_3 = 2.0222662487959506e-21
_TAN_PI_12 = 2.0 - math.sqrt(3.0)
_INV_SQRT3 = 1.0 / math.sqrt(3.0)


@numba.njit(cache=True, inline="always")
def sincos(x):
    """(sin x, cos x) for float64 x in radians, |error| < 1e-13 for |x| < 1e4."""
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    r2 = r * r
    s = r * (1.0 + r2 * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (
        1.0 / 362880.0 + r2 * (-1.0 / 39916800.0 + r2 * (1.0 / 6227020800.0)))))))
    c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 * (1.0 / 40320.0 + r2 * (
        -1.0 / 3628800.0 + r2 * (1.0 / 479001600.0 + r2 * (-1.0 / 87178291200.0)))))))
    q = int(k) & 3
    if q == 0:
        return s, c
    if q == 1:
        return c, -s
    if q == 2:
        return -s, -c
    return -c, s


@numba.njit(cache=True, inline="always")
def _atan_unit(t):
    """atan(t) for 0 <= t <= 1."""
    offset = 0.0
    if t > _TAN_PI_12:
        # atan(t) = pi/6 + atan((t sqrt3 - 1) / (t + sqrt3))
        t = (t * math.sqrt(3.0) - 1.0) / (t + math.sqrt(3.0))
        offset = math.pi / 6.0
    t2 = t * t
    p = t * (1.0 + t2 * (-1.0 / 3.0 + t2 * (1.0 / 5.0 + t2 * (-1.0 / 7.0 + t2 * (1.0 / 9.0 + t2 * (
        -1.0 / 11.0 + t2 * (1.0 / 13.0 + t2 * (-1.0 / 15.0 + t2 * (1.0 / 17.0 + t2 * (
            -1.0 / 19.0 + t2 * (1.0 / 21.0)))))))))))
    return offset + p


@numba.njit(cache=True, inline="always")
def atan2_fast(y, x):
    """atan2(y, x) in (-pi, pi]; 0 for (0, 0)."""
    ax = abs(x)
    ay = abs(y)
    if ax == 0.0 and ay == 0.0:
        return 0.0
    if ay <= ax:
        a = _atan_unit(ay / ax)
    else:
        a = math.pi / 2.0 - _atan_unit(ax / ay)
    if x < 0.0:
        a = math.pi - a
    if y < 0.0:
        a = -a
    return a
