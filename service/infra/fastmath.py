"""Polynomial sin/cos and atan2 for the numba kernels: the one fast-math module.

Two variants of each function, with different polynomials, kept under distinct names because
the kernels that use them must keep their results bit for bit:

* :func:`sincos`, :func:`atan2_fast` - branch-light, for scalar use in the renderer (ray caster,
  surfaces); the precomputed tables were rendered with them.
* :func:`sincos_vec`, :func:`atan2_vec` - branch-free (arithmetic blends instead of
  branches) and compiled with ``fastmath``, so loops calling them vectorise; used by the BRDF
  models (:mod:`brdfdiff.brdf.models`, the MERL reader) and CIEDE2000
  (:mod:`brdfdiff.metrics.color`).  Formerly ``brdfdiff.brdf.fastmath``.

Accuracy (checked against numpy over dense samples in tests/service/metrics/test_fastmath.py):
:func:`sincos` and :func:`sincos_vec` absolute error < 1e-13 for |x| <= 1e4 (measured 2e-14);
:func:`atan2_fast` < 1e-14 (measured 3e-15, a few ulp); :func:`atan2_vec` < 1e-11 (the
truncation of its series; measured 9e-12).

Scalar variants:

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

from brdfdiff.infra.kernel_cache import kernel

__all__ = ["sincos", "atan2_fast", "sincos_vec", "atan2_vec"]

_TWO_OVER_PI = 2.0 / math.pi
_PIO2_1 = 1.5707963267341256
_PIO2_2 = 6.077100506506192e-11
_PIO2_3 = 2.0222662487959506e-21
_TAN_PI_12 = 2.0 - math.sqrt(3.0)
_INV_SQRT3 = 1.0 / math.sqrt(3.0)


@kernel(inline="always")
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


@kernel(inline="always")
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


@kernel(inline="always")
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


# --- vectorisable variants (formerly brdfdiff.brdf.fastmath) ----------------------------------
#
# ``math.sin``/``math.cos`` compile to scalar libm calls that LLVM cannot vectorise (no SVML
# here), and they dominate the cost of evaluating a BRDF from angles.  Same Cody-Waite
# reduction and Taylor polynomials (degree 13/14) as :func:`sincos`, but the quadrant is
# selected by arithmetic blends, not branches; the atan2 reduces to ``|u| <= tan(pi/8)`` with
# a degree-23 odd Taylor polynomial (truncation error < 1e-11), not to ``tan(pi/12)``.


@kernel(fastmath=True, inline="always", error_model="numpy")
def sincos_vec(x):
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


@kernel(fastmath=True, inline="always", error_model="numpy")
def atan2_vec(y, x):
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
