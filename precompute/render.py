"""Exact ray casting of an analytic height field, with shadow rays and local frames.

Method
------
A ray ``o + t d`` meets the surface where ``g(t) = o_z + t d_z - f(o_x + t d_x, o_y + t d_y)``
changes sign from positive (above) to non-positive inside the surface's domain.  The domain is
covered by an N x N grid of cells; for each cell we store a bound ``[zmin, zmax]`` of ``f`` and a
bound ``G`` of ``|grad f|``, both taken from a dense sub-sampling of the cell widened by a
Lipschitz margin (see :func:`cell_bounds`).  The ray walks the cells in order (2D DDA,
Amanatides & Woo 1987).  A cell whose bound the ray passes above is skipped whole.  Inside a
candidate cell the ray advances by ``|g| / K`` with ``K = |d_z| + |d_xy| G``: over such a step
``g`` cannot reach zero, so no root is skipped (Lipschitz stepping, Hart 1996), however thin the
feature.  When ``g`` is small a Newton step proposes a bracket; the bracket is then refined by
safeguarded Newton-bisection (Press et al., *Numerical Recipes*, ``rtsafe``) to a width of
``1e-10`` m along the ray, so the hit point lies within 1e-10 m of a root of ``g``.

Shadow rays use the same walk from the hit point toward the light and stop at the first sign
change.  Everything here is numerical: arrays in, arrays out, no I/O.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from .scene import Camera, PointLight
from .surfaces import (
    HS_RADIUS,
    KIND_BLOB,
    KIND_SPHERE,
    KIND_SURFACE1,
    KIND_SURFACE2,
    KIND_SURFACE3,
    KIND_WAVES,
    height_and_gradient,
    kernel_params,
)
from ._fastmath import atan2_fast
from brdfdiff.errors import InvalidInput

__all__ = ["DirectionImage", "render_directions", "cell_bounds", "pole_bounds", "trace_rays",
           "TANGENT_FIELDS", "RENDERER_VERSION"]

#: Version of the ray caster's results, stored in every table (``renderer_version``); a table
#: store rebuilds tables written by another version.  2: rigorous bounds at surface1's pole.
#: 3: a hit on the steep rim of HS (r -> k, slope -> infinity) keeps the surface's normal;
#: the vertical-wall normal is only for a hit on surface3's jump circle.
RENDERER_VERSION = 3

#: Tangent fields: radial/azimuthal reference directions, world +x, or the swirl (the radial
#: direction turned by a closed-form angle field), projected on the tangent plane.
TANGENT_FIELDS = {"radial": 0, "azimuthal": 1, "fixed": 2, "swirl": 3}

#: Swirl field: the reference direction has azimuth ``phi + SWIRL_TURN sin(2 pi SWIRL_FREQ x)
#: sin(2 pi SWIRL_FREQ y)`` (radians; frequency in cycles/m), like the overlapping brushed
#: circles of an engine-turned metal finish.
SWIRL_TURN = math.pi
SWIRL_FREQ = 20.0

_SUBSAMPLES = 3  # samples per cell edge used for the cell bounds
_SAFETY = 1.5  # factor on sampled gradient bounds
_NEWTON_EPS = 1e-4  # g below which a Newton bracket is tried (m)
_MAX_STEPS = 200_000  # per ray, guards singular points (surface1's pole)
#: Second-derivative bound that marks a cell meeting a vertical tangent (a hemisphere rim):
#: no finite bound holds there, so steps are Lipschitz only and not trusted past the cell.
_RIM_HMAX = 1e12


@numba.njit(cache=True, parallel=True)
def _cell_bounds_kernel(kind, p, lo, size, n, sub, sing_lo, sing_hi, zmin, zmax, gmax, hmax):
    # The parallel loop only hands out rows: its body is one call, so numba's parfor passes
    # (whose cost grows with the size of the loop body) see a few statements, and the row
    # kernel is compiled by the ordinary pipeline (same arithmetic, same results).  The index
    # is cast because parfors type it uint64 in the gufunc and int64 before: one
    # specialisation of the row kernel instead of two.
    for i in numba.prange(n):
        _cell_bounds_row(np.int64(i), kind, p, lo, size, n, sub, sing_lo, sing_hi,
                         zmin, zmax, gmax, hmax)


@numba.njit(cache=True)
def _cell_bounds_row(i, kind, p, lo, size, n, sub, sing_lo, sing_hi, zmin, zmax, gmax, hmax):
    """Bounds of the cells ``[i, :]`` (see :func:`cell_bounds`)."""
    h = size / n
    hs = h / sub
    m = sub + 1
    fxs = np.empty((m, m))
    fys = np.empty((m, m))
    ins = np.empty((m, m), np.bool_)
    for j in range(n):
        fmin = np.inf
        fmax = -np.inf
        gm = 0.0
        for a in range(m):
            x = lo + i * h + a * hs
            for b in range(m):
                y = lo + j * h + b * hs
                f, fx, fy, inside = height_and_gradient(kind, p, x, y)
                ins[a, b] = inside
                fxs[a, b] = fx
                fys[a, b] = fy
                if inside:
                    fmin = min(fmin, f)
                    fmax = max(fmax, f)
                    gm = max(gm, math.sqrt(fx * fx + fy * fy))
        if fmax < fmin:
            zmin[i, j] = np.inf
            zmax[i, j] = -np.inf
            gmax[i, j] = 0.0
            hmax[i, j] = 0.0
            continue
        # Second-derivative bound from gradient differences of neighbouring samples.
        hm = 0.0
        for a in range(m):
            for b in range(m):
                if not ins[a, b]:
                    continue
                if a + 1 < m and ins[a + 1, b]:
                    d = math.hypot(fxs[a + 1, b] - fxs[a, b], fys[a + 1, b] - fys[a, b])
                    hm = max(hm, d / hs)
                if b + 1 < m and ins[a, b + 1]:
                    d = math.hypot(fxs[a, b + 1] - fxs[a, b], fys[a, b + 1] - fys[a, b])
                    hm = max(hm, d / hs)
        g_bound = _SAFETY * (gm + hm * hs) + 1e-3
        margin = g_bound * hs * 0.7072 + 1e-6
        rim = False
        # Near a circle where f has a vertical tangent (a hemisphere rim, sqrt-like), f can
        # rise by up to sqrt(2 rho d) within a distance d of a sample: widen the bound.
        if sing_hi > 0.0:
            cx0 = lo + i * h
            cy0 = lo + j * h
            qx = min(max(0.0, cx0), cx0 + h)
            qy = min(max(0.0, cy0), cy0 + h)
            rmin = math.sqrt(qx * qx + qy * qy)
            fx_ = max(abs(cx0), abs(cx0 + h))
            fy_ = max(abs(cy0), abs(cy0 + h))
            rmax = math.sqrt(fx_ * fx_ + fy_ * fy_)
            if rmax >= sing_lo and rmin <= sing_hi:
                margin += 1.2 * math.sqrt(2.0 * sing_hi * hs * 0.7072)
                g_bound = max(g_bound, 30.0)
                rim = True
        zmin[i, j] = fmin - margin
        zmax[i, j] = fmax + margin
        gmax[i, j] = g_bound
        # No curvature bound holds at a vertical tangent: Lipschitz steps only there.
        hmax[i, j] = _RIM_HMAX if rim else 2.0 * _SAFETY * hm + 1e-2


def singular_annulus(kind: int, packed: np.ndarray) -> tuple[float, float]:
    """Radii (m) between which f has a vertical tangent: hemisphere rims; (0, 0) if none."""
    if kind == KIND_SPHERE:
        return float(packed[0]), float(packed[0])
    if kind == KIND_BLOB:
        return 0.8 * float(packed[0]), 1.2 * float(packed[0])
    if kind in (KIND_SURFACE2, KIND_SURFACE3):
        return HS_RADIUS, HS_RADIUS
    if kind == KIND_WAVES and packed[4] > 0.0:
        return HS_RADIUS, HS_RADIUS
    return 0.0, 0.0


def cell_bounds(kind: int, packed: np.ndarray, half_size: float, n: int):
    """Per-cell bounds of height and gradient magnitude over ``[-half_size, half_size]^2``.

    Bounds come from ``(sub + 1)^2`` samples per cell: ``G`` is 1.5 times the largest sampled
    ``|grad f|`` plus the sampled gradient change over a sub-cell, and the height bound is
    widened by ``G`` times half a sub-cell diagonal.  Cells that meet a circle where f has a
    vertical tangent (:func:`singular_annulus`) are widened by ``1.2 sqrt(2 rho d)`` with d half
    a sub-cell diagonal, the most a sqrt-like rim can rise between samples.  Cells holding no
    domain sample are marked empty (``zmin = +inf``).

    Returns
    -------
    zmin, zmax, gmax, hmax : ndarray of shape (n, n)
        Height bounds (m), gradient bound and second-derivative bound (1/m), indexed
        ``[ix, iy]`` (x index first).
    """
    zmin = np.empty((n, n))
    zmax = np.empty((n, n))
    gmax = np.empty((n, n))
    hmax = np.empty((n, n))
    _cell_bounds_kernel(
        kind, kernel_params(packed), -half_size, 2 * half_size, n, _SUBSAMPLES,
        *singular_annulus(kind, packed), zmin, zmax, gmax, hmax,
    )
    if kind == KIND_WAVES:
        _waves_bounds(packed, -half_size, 2 * half_size / n, n, zmin, zmax, gmax, hmax)
    return zmin, zmax, gmax, hmax


def _waves_bounds(packed, lo, h, n, zmin, zmax, gmax, hmax) -> None:
    """Rigorous cell bounds of the waves family from its formula.

    ``f = T(r) w(x, y) + hs HS(r) (1 - T(r)) + cap(r)``
    (:func:`~brdfdiff.precompute.surfaces._waves`) with ``|w| <= A = s sqrt(m)``,
    ``|grad w| <= k A`` and ``|hess w| <= k^2 A``, ``k = 2 pi nu``.

    * Cells with ``r >= 1.5 k_HS`` everywhere (all but a few): ``T = 1`` and HS is constant, so
      ``f = w + cap``; with the cap's slope ``r / sqrt(R^2 - r^2)`` and curvature
      ``R^2 / (R^2 - r^2)^(3/2)`` at the cell's largest radius, ``G = k A + cap'`` and
      ``H = k^2 A + cap''`` exactly bound the gradient and second derivative, and the height
      lies in ``[cap(r_max) - A, cap(r_min) + A]`` and within ``G`` times half a sub-cell
      diagonal of the samples; the tighter of the two is kept.
    * Cells that reach into the blend ring or the hemisphere keep the sampled bounds, widened
      by twice the wave term's own bounds (a sampled gradient can miss it by that much) and
      the quintic blend's ``|T'| <= 1.875 / D``, ``|T''| <= 5.78 / D^2`` (``D = k_HS / 2``).
    """
    s, nu, m, R = float(packed[0]), float(packed[1]), float(packed[2]), float(packed[3])
    amp = s * math.sqrt(m)
    k = 2.0 * math.pi * nu
    edges = lo + h * np.arange(n + 1)
    a, b = edges[:-1], edges[1:]
    near = np.where((a <= 0.0) & (b >= 0.0), 0.0, np.minimum(np.abs(a), np.abs(b)))
    far = np.maximum(np.abs(a), np.abs(b))
    rmin = np.hypot(near[:, None], near[None, :])
    rmax = np.minimum(np.hypot(far[:, None], far[None, :]), 1.0)
    full = np.isfinite(zmin)
    q = np.sqrt(np.maximum(R * R - rmax * rmax, 0.0))
    # (where the protruding sphere turns vertical, R = 1 at the rim, the sampled bounds stay)
    outer = full & (rmin >= 1.5 * HS_RADIUS) & (q > 1e-3)
    q = np.maximum(q, 1e-3)
    cap_slope = rmax / q
    cap_curv = R * R / q**3
    g_out = k * amp + cap_slope
    h_out = k * k * amp + cap_curv
    # sample heights are exact values of f: the sampled bounds widened by the exact G hold
    zs_lo = zmin + (gmax - g_out) * (h / _SUBSAMPLES) * 0.7072  # undo the sampled margin ...
    zs_hi = zmax - (gmax - g_out) * (h / _SUBSAMPLES) * 0.7072  # ... and apply G = g_out
    cap_lo = np.sqrt(R * R - rmax * rmax) - R - amp
    cap_hi = np.sqrt(np.maximum(R * R - rmin * rmin, 0.0)) - R + amp
    zmin[outer] = np.maximum(zs_lo, cap_lo)[outer]
    zmax[outer] = np.minimum(zs_hi, cap_hi)[outer]
    gmax[outer] = g_out[outer]
    hmax[outer] = h_out[outer]
    inner = full & ~outer
    width = 0.5 * HS_RADIUS
    d1, d2 = 1.875 / width, 5.78 / width**2
    g_wave = k * amp + d1 * amp
    h_wave = k * k * amp + 2.0 * d1 * k * amp + d2 * amp
    margin = 2.0 * g_wave * (h / _SUBSAMPLES) * 0.7072
    zmin[inner] -= margin
    zmax[inner] += margin
    gmax[inner] += 2.0 * g_wave
    hmax[inner] += 2.0 * h_wave


#: Cells within this many cell widths of surface1's pole get the polar bounds of
#: :func:`pole_bounds`.
_POLE_CELLS = 4


def pole_bounds(kind: int, packed: np.ndarray, half_size: float, n: int,
                zmin, zmax, gmax, hmax) -> np.ndarray:
    """Rigorous bounds for the cells around a pole where f depends on phi at r = 0.

    surface1 (Eq. 1) is ``f = s sin(na phi) (r + 1) cos(nr pi r) + cap(r)``: at r = 0 it takes
    every value in [-s, s] depending on phi, so no gradient bound holds in a cell at the pole and
    sampled bounds there are wrong (measured: 3 of 300 rays aimed within 2 mm of the pole
    reported a later crossing).  In the cells within :data:`_POLE_CELLS` cell widths of the pole
    this sets, from the formula, ``zmin``/``zmax`` to bounds of f over the cell, ``gmax`` and
    ``hmax`` to +inf (which marks the cell), and returns ``sup |df/dr|`` and ``sup |df/dphi|``;
    the walk then bounds ``|dg/dt| <= |d_z| + |d_xy| sup|f_r| + sup|f_phi| |dphi/dt|`` with
    ``dphi/dt = (o_x d_y - o_y d_x) / r^2`` and a lower bound of r over each step.

    Returns
    -------
    ndarray, shape (n, n, 2)
        ``sup |df/dr|`` (dimensionless) and ``sup |df/dphi|`` (m) where set, else 0.  The other
        arrays are modified in place.
    """
    polar = np.zeros((n, n, 2))
    if kind != KIND_SURFACE1:
        return polar
    s, nr, na, big_r = (float(v) for v in packed[:4])
    h = 2.0 * half_size / n
    edges = -half_size + h * np.arange(n + 1)
    lo_x, hi_x = edges[:-1, None], edges[1:, None]
    lo_y, hi_y = edges[None, :-1], edges[None, 1:]
    qx = np.clip(0.0, lo_x, hi_x)
    qy = np.clip(0.0, lo_y, hi_y)
    rmin = np.hypot(qx, qy)
    rmax = np.hypot(np.maximum(abs(lo_x), abs(hi_x)), np.maximum(abs(lo_y), abs(hi_y)))
    near = (rmin < _POLE_CELLS * h) & (rmax < 1.0) & (zmin <= zmax)
    r_lo, r_hi = rmin[near], rmax[near]
    cap_lo = np.sqrt(big_r * big_r - r_hi * r_hi) - big_r
    cap_hi = np.sqrt(big_r * big_r - r_lo * r_lo) - big_r
    amp = s * (1.0 + r_hi)  # |sin| <= 1, |(r + 1) cos| <= 1 + r
    zmin[near] = cap_lo - amp - 1e-9
    zmax[near] = cap_hi + amp + 1e-9
    gmax[near] = np.inf
    hmax[near] = np.inf
    # f_r = s a db/dr + dcap/dr, db/dr = cos - (r + 1) nr pi sin;  f_phi = s na cos(na phi) b
    fr = s * (1.0 + (1.0 + r_hi) * nr * math.pi) + r_hi / np.sqrt(big_r**2 - r_hi**2)
    polar[near, 0] = 1.0001 * fr + 1e-9  # > 0: also the walk's mark of a pole cell
    polar[near, 1] = 1.0001 * s * na * (1.0 + r_hi) + 1e-9
    return polar


@numba.njit(cache=True, inline="always")
def _polar_step_bound(ox, oy, dx, dy, t, adz, hxy, lperp, rho, fr_b, fphi_b):
    """(K, longest step) for a step from t in a pole cell (see :func:`pole_bounds`).

    Over a step of horizontal length <= r(t) / 2, r stays >= max(r(t) / 2, rho) with rho the
    ray's closest approach to the pole, so ``|dphi/dt| <= lperp / max(r(t)/2, rho)^2``.
    """
    if hxy <= 1e-300:
        return adz, np.inf  # a vertical ray: f is constant along it, |g'| = |d_z|
    x = ox + t * dx
    y = oy + t * dy
    half = 0.5 * math.sqrt(x * x + y * y)
    if half > rho:
        rlo = half
        longest = half / max(hxy, 1e-300)
    else:
        rlo = rho
        longest = np.inf
    dphi = lperp / (rlo * rlo) if rlo > 0.0 else np.inf
    return adz + hxy * fr_b + fphi_b * dphi, longest


@numba.njit(cache=True, inline="always")
def _g(kind, p, ox, oy, oz, dx, dy, dz, t):
    f, fx, fy, inside = height_and_gradient(kind, p, ox + t * dx, oy + t * dy)
    g = oz + t * dz - f
    dg = dz - fx * dx - fy * dy
    return g, dg, inside


@numba.njit(cache=True, inline="always")
def _safe_step(g, dg, k, mq):
    """Largest step over which g (> 0, slope dg) provably stays positive.

    Two bounds hold along the ray inside a cell: ``|g'| <= k`` (Lipschitz) and ``|g''| <= mq``,
    so ``g(t + h) >= g + dg h - mq h^2 / 2``; the step is the larger of ``g / k`` and the first
    positive root of that quadratic, ``(dg + sqrt(dg^2 + 2 mq g)) / mq``, written without
    cancellation for either sign of dg (``2 g / (sqrt(...) - dg)`` for dg <= 0): the
    rationalised form divides by zero in floating point when dg > 0 and 2 mq g is below the
    rounding of dg^2 (a grazing ray far above the surface).
    """
    lip = g / k
    if mq > 0.0:
        root = math.sqrt(dg * dg + 2.0 * mq * g)
        quad = (dg + root) / mq if dg > 0.0 else 2.0 * g / (root - dg)
    else:
        quad = g / -dg if dg < 0.0 else np.inf
    return max(lip, quad)


@numba.njit(cache=True)
def _refine(kind, p, ox, oy, oz, dx, dy, dz, a, b, ga, dga):
    """Root of g in [a, b] with g(a) > 0 >= g(b): safeguarded Newton-bisection (rtsafe).

    Stops when the bracket is narrower than 1e-12 m or ``|g| < 1e-12`` m, so the returned t
    is within 1e-12 m of a root (or, where f has a jump, of the jump).
    """
    # First guess: the Newton step from the known point a (g(a) = ga > 0, slope dga).
    t = a - ga / dga if dga < 0.0 else 0.5 * (a + b)
    if not (a < t < b):
        t = 0.5 * (a + b)
    for it in range(160):
        g, dg, inside = _g(kind, p, ox, oy, oz, dx, dy, dz, t)
        if not inside:
            g = 1.0
        if g > 0.0:
            a = t
        else:
            b = t
        if b - a < 1e-12 or (inside and abs(g) < 1e-12):
            return t
        # Newton where it stays inside the bracket; every third step bisects, so the bracket
        # at least halves every three iterations even where f has an infinite slope.
        if it % 3 != 2 and inside and dg != 0.0:
            tn = t - g / dg
            if a < tn < b:
                t = tn
                continue
        t = 0.5 * (a + b)
    return t


@numba.njit(cache=True, inline="always")
def _next_circle_crossing(ox, oy, dx, dy, radius, t):
    """Smallest t' > t where the ray's (x, y) crosses the circle of ``radius``; inf if none."""
    a = dx * dx + dy * dy
    if a < 1e-30:
        return np.inf
    b = ox * dx + oy * dy
    c = ox * ox + oy * oy - radius * radius
    disc = b * b - a * c
    if disc <= 0.0:
        return np.inf
    sq = math.sqrt(disc)
    t1 = (-b - sq) / a
    t2 = (-b + sq) / a
    if t1 > t + 1e-13:
        return t1
    if t2 > t + 1e-13:
        return t2
    return np.inf


@numba.njit(cache=True)
def _trace_one(
    kind, p, lo, n, cells, zlo, zhi, ox, oy, oz, dx, dy, dz, tmax, shadow, cut
):
    """Walk one ray; return the hit distance t, or -1 for no hit (shadow: any hit, t > 0)."""
    size = -2.0 * lo
    h = size / n
    # Clip to the slab zlo <= z <= zhi and to the domain square.
    t0 = 0.0
    t1 = tmax
    if abs(dz) < 1e-15:
        if oz < zlo or oz > zhi:
            return -1.0
    else:
        ta = (zlo - oz) / dz
        tb = (zhi - oz) / dz
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    for o, d in ((ox, dx), (oy, dy)):
        if abs(d) < 1e-15:
            if o < lo or o > -lo:
                return -1.0
        else:
            ta = (lo - o) / d
            tb = (-lo - o) / d
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
    if t0 >= t1:
        return -1.0
    # DDA setup at t0 (nudged into the cell).
    x = ox + t0 * dx
    y = oy + t0 * dy
    ix = min(max(int((x - lo) / h), 0), n - 1)
    iy = min(max(int((y - lo) / h), 0), n - 1)
    if dx > 0:
        stepx = 1
        tdx = h / dx
        tnx = (lo + (ix + 1) * h - ox) / dx
    elif dx < 0:
        stepx = -1
        tdx = -h / dx
        tnx = (lo + ix * h - ox) / dx
    else:
        stepx = 0
        tdx = np.inf
        tnx = np.inf
    if dy > 0:
        stepy = 1
        tdy = h / dy
        tny = (lo + (iy + 1) * h - oy) / dy
    elif dy < 0:
        stepy = -1
        tdy = -h / dy
        tny = (lo + iy * h - oy) / dy
    else:
        stepy = 0
        tdy = np.inf
        tny = np.inf
    hxy = math.sqrt(dx * dx + dy * dy)
    adz = abs(dz)
    lperp = abs(ox * dy - oy * dx)  # = hxy * (closest approach of the ray's xy line to r = 0)
    rho = lperp / hxy if hxy > 1e-300 else 0.0
    # State: the last point known to be above the surface inside the domain.
    have_above = False
    t_above = 0.0
    g_above = 0.0  # g and slope at t_above when it was evaluated (slope 0: unknown)
    dg_above = 0.0
    steps = 0
    tc = t0
    while tc < t1 and 0 <= ix < n and 0 <= iy < n:
        tcell_end = min(tnx, tny, t1)
        cmin = cells[ix, iy, 0]
        cmax = cells[ix, iy, 1]
        if cmin <= cmax:
            za = oz + tc * dz
            zb = oz + tcell_end * dz
            zlow = min(za, zb)
            if zlow > cmax:
                # Entirely above the surface in this cell: g > 0 on the whole segment.
                have_above = True
                t_above = tcell_end
                dg_above = 0.0
            else:
                polar = cells[ix, iy, 4] > 0.0  # a pole cell (pole_bounds): per-step bounds
                k = 0.0 if polar else adz + hxy * cells[ix, iy, 2]
                mq = np.inf if polar else hxy * hxy * cells[ix, iy, 3]
                t = tc
                while True:
                    steps += 1
                    if steps > _MAX_STEPS:
                        return -1.0
                    g, dg, inside = _g(kind, p, ox, oy, oz, dx, dy, dz, t)
                    longest = np.inf
                    if polar:
                        k, longest = _polar_step_bound(ox, oy, dx, dy, t, adz, hxy, lperp, rho,
                                                       cells[ix, iy, 4], cells[ix, iy, 5])
                    if inside:
                        if g <= 0.0:
                            if have_above:
                                if shadow:
                                    return t
                                return _refine(
                                    kind, p, ox, oy, oz, dx, dy, dz, t_above, t, g_above, dg_above
                                )
                            step = _safe_step(-g, -dg, k, mq)
                        else:
                            have_above = True
                            t_above = t
                            g_above = g
                            dg_above = dg
                            # (not in pole cells: the bracket could hold several roots)
                            if g < _NEWTON_EPS and dg < 0.0 and not polar:
                                tn = t + 1.5 * g / (-dg)
                                if tn <= tcell_end:
                                    gn, dgn, insn = _g(kind, p, ox, oy, oz, dx, dy, dz, tn)
                                    if insn and gn <= 0.0:
                                        if shadow:
                                            return tn
                                        return _refine(
                                            kind, p, ox, oy, oz, dx, dy, dz, t, tn, g, dg
                                        )
                            step = _safe_step(g, dg, k, mq)
                        # Above the cell bound for the rest of the cell: skip it.
                        if dz >= 0.0 and oz + t * dz > cmax and g > 0.0:
                            have_above = True
                            t_above = tcell_end
                            dg_above = 0.0
                            break
                    else:
                        have_above = False
                        step = h / _SUBSAMPLES / max(hxy, 1e-12)
                    step = max(min(step, longest), 1e-9)
                    if cut > 0.0:
                        # f may jump on the circle r = cut (surface3's m2): never step across
                        # it; land just past it so the jump's sign change is bracketed.
                        tc_next = _next_circle_crossing(ox, oy, dx, dy, cut, t)
                        if tc_next < t + step and tc_next < tcell_end:
                            step = tc_next - t + 1e-11
                    if t + step >= tcell_end:
                        # g stays positive to the cell's end by the step bound, except in a
                        # rim cell: |grad f| has no bound at the vertical tangent there, so
                        # the bracket keeps the last point evaluated above (else it could
                        # start at a cell end already below the surface, and "refine" to it)
                        if inside and g > 0.0 and cells[ix, iy, 3] < _RIM_HMAX:
                            have_above = True
                            t_above = tcell_end
                            dg_above = 0.0
                        break
                    t += step
        else:
            have_above = False
        tc = tcell_end
        # Branch-free advance (selects instead of a jump): which edge comes next is close to
        # random along a ray, so a branch here is mispredicted about half the time.
        adv_x = tnx < tny
        ix += stepx if adv_x else 0
        iy += 0 if adv_x else stepy
        tnx += tdx if adv_x else 0.0
        tny += 0.0 if adv_x else tdy
    return -1.0


@numba.njit(cache=True, inline="always")
def _local_angles(vx, vy, vz, tx, ty, tz, bx, by, bz, nx, ny, nz):
    """theta, phi (radians, phi in [0, 2 pi)) and the local (x, y, z) of a world unit vector
    in the frame (t, b, n)."""
    x = vx * tx + vy * ty + vz * tz
    y = vx * bx + vy * by + vz * bz
    z = vx * nx + vy * ny + vz * nz
    theta = atan2_fast(math.sqrt(x * x + y * y), z)  # = acos(z) for a unit vector
    phi = atan2_fast(y, x)
    if phi < 0.0:
        phi += 2.0 * math.pi
    if phi >= 2.0 * math.pi:
        phi = 0.0
    return theta, phi, x, y, z


@numba.njit(cache=True, inline="always")
def _onion_bins_xyz(x, y, z):
    """Onion-slice bins (beta, alpha) of a local unit vector (see the coverage module)."""
    beta = math.degrees(atan2_fast(x, math.sqrt(y * y + z * z)))  # = asin(x), unit vector
    alpha = math.degrees(atan2_fast(y, z))
    kb = min(max(int(math.floor((beta + 90.0) / 15.0 + 0.5)), 0), 12)
    ka = min(max(int(math.floor((alpha + 90.0) / 15.0 + 0.5)), 0), 12)
    return kb, ka


@numba.njit(cache=True, parallel=True)
def _render_kernel(
    kind, p, lo, n, cells, zlo, zhi, cut, cam, plane_u, plane_v, basis,
    light, tangent_field, th_i, ph_i, th_v, ph_v, ldist, pos, nrm, tan, mask, onion_bin, hd_bin,
):
    # One call per row (see _cell_bounds_kernel): a parfor body of a few statements instead of
    # the whole per-pixel code, which took numba's parfor passes most of the compile time.
    for row in numba.prange(plane_v.shape[0]):
        _render_row(
            np.int64(row), kind, p, lo, n, cells, zlo, zhi, cut, cam, plane_u, plane_v, basis,
            light, tangent_field, th_i, ph_i, th_v, ph_v, ldist, pos, nrm, tan, mask, onion_bin,
            hd_bin,
        )


@numba.njit(cache=True)
def _render_row(
    row, kind, p, lo, n, cells, zlo, zhi, cut, cam, plane_u, plane_v, basis,
    light, tangent_field, th_i, ph_i, th_v, ph_v, ldist, pos, nrm, tan, mask, onion_bin, hd_bin,
):
    """Primary and shadow rays of the pixels of image row ``row`` (see render_directions)."""
    wid = plane_u.shape[0]
    nan = np.float32(np.nan)
    for col in range(wid):
        onion_bin[row, col] = -1
        hd_bin[row, col] = -1
        # Ray through the pixel centre: normalize(forward + u right + v up).
        dx = (basis[2, 0] + plane_u[col] * basis[0, 0]) + plane_v[row] * basis[1, 0]
        dy = (basis[2, 1] + plane_u[col] * basis[0, 1]) + plane_v[row] * basis[1, 1]
        dz = (basis[2, 2] + plane_u[col] * basis[0, 2]) + plane_v[row] * basis[1, 2]
        dl = math.sqrt(dx * dx + dy * dy + dz * dz)
        dx /= dl
        dy /= dl
        dz /= dl
        t = _trace_one(
            kind, p, lo, n, cells, zlo, zhi, cam[0], cam[1], cam[2],
            dx, dy, dz, 1e3, False, cut,
        )
        if t < 0.0:
            mask[row, col] = 0
            th_i[row, col] = nan
            ph_i[row, col] = nan
            th_v[row, col] = nan
            ph_v[row, col] = nan
            ldist[row, col] = nan
            for k in range(3):
                pos[row, col, k] = nan
                nrm[row, col, k] = nan
                tan[row, col, k] = nan
            continue
        x = cam[0] + t * dx
        y = cam[1] + t * dy
        f, fx, fy, inside = height_and_gradient(kind, p, x, y)
        z_ray = cam[2] + t * dz
        r = math.sqrt(x * x + y * y)
        gap = abs(z_ray - f)
        # The refined t is within 1e-12 m of the first sign change of g = z_ray - f.  Where f
        # is continuous that is the hit, even where |g| is large: on the steep rim of HS
        # (r -> k, where the slope grows without bound) 1e-12 m along the ray is up to tens
        # of micrometres in f.  Only on the circle where f jumps (surface3's m2 cut, r = cut)
        # does the bracket close on the step itself: the ray then meets its vertical wall.
        on_wall = cut > 0.0 and gap > 1e-6 and abs(r - cut) < 1e-8
        if not on_wall:
            z = f if gap <= 1e-6 else z_ray  # on the surface; the ray's point where steep
            m = max(abs(fx), abs(fy))
            if m < 1e150:
                inv = 1.0 / math.sqrt(fx * fx + fy * fy + 1.0)
                nx = -fx * inv
                ny = -fy * inv
                nz = inv
            elif m < np.inf:  # a slope too steep to square: the normal is horizontal
                ux = fx / m
                uy = fy / m
                ul = math.sqrt(ux * ux + uy * uy)
                nx = -ux / ul
                ny = -uy / ul
                nz = 0.0
            else:  # exactly on the rim of HS: the limit, radial and outward
                nx = x / r
                ny = y / r
                nz = 0.0
        else:
            # The root bracket closed on a jump of f (surface3's m2 cut at r = s): the ray
            # meets the vertical wall of that step; its normal is radial, facing the ray.
            z = z_ray
            sgn = -1.0 if (x * dx + y * dy) > 0.0 else 1.0
            nx = sgn * x / r
            ny = sgn * y / r
            nz = 0.0
        # Tangent: reference direction projected orthogonally onto the tangent plane.
        if tangent_field == 2 or r < 1e-12:
            ax, ay = 1.0, 0.0
        elif tangent_field == 0:
            ax, ay = x / r, y / r
        elif tangent_field == 1:
            ax, ay = -y / r, x / r
        else:
            # swirl: e_r turned by SWIRL_TURN sin(2 pi f x) sin(2 pi f y)
            turn = SWIRL_TURN * math.sin(2.0 * math.pi * SWIRL_FREQ * x) * math.sin(
                2.0 * math.pi * SWIRL_FREQ * y)
            ct = math.cos(turn)
            st = math.sin(turn)
            ax = (x * ct - y * st) / r
            ay = (y * ct + x * st) / r
        an = ax * nx + ay * ny
        tx = ax - an * nx
        ty = ay - an * ny
        tz = -an * nz
        tl = math.sqrt(tx * tx + ty * ty + tz * tz)
        if tl < 1e-9:  # reference parallel to the normal: use the other horizontal axis
            ax, ay = -ay, ax
            an = ax * nx + ay * ny
            tx = ax - an * nx
            ty = ay - an * ny
            tz = -an * nz
            tl = math.sqrt(tx * tx + ty * ty + tz * tz)
        tx /= tl
        ty /= tl
        tz /= tl
        bx = ny * tz - nz * ty
        by = nz * tx - nx * tz
        bz = nx * ty - ny * tx
        pos[row, col, 0] = x
        pos[row, col, 1] = y
        pos[row, col, 2] = z
        nrm[row, col, 0] = nx
        nrm[row, col, 1] = ny
        nrm[row, col, 2] = nz
        tan[row, col, 0] = tx
        tan[row, col, 1] = ty
        tan[row, col, 2] = tz
        lx = light[0] - x
        ly = light[1] - y
        lz = light[2] - z
        ld = math.sqrt(lx * lx + ly * ly + lz * lz)
        lx /= ld
        ly /= ld
        lz /= ld
        vx = cam[0] - x
        vy = cam[1] - y
        vz = cam[2] - z
        vd = math.sqrt(vx * vx + vy * vy + vz * vz)
        vx /= vd
        vy /= vd
        vz /= vd
        a_ti, a_pi, xi, yi, zi = _local_angles(lx, ly, lz, tx, ty, tz, bx, by, bz, nx, ny, nz)
        a_tv, a_pv, xv, yv, zv = _local_angles(vx, vy, vz, tx, ty, tz, bx, by, bz, nx, ny, nz)
        th_i[row, col] = a_ti
        ph_i[row, col] = a_pi
        th_v[row, col] = a_tv
        ph_v[row, col] = a_pv
        ldist[row, col] = ld
        if lx * nx + ly * ny + lz * nz <= 0.0:
            mask[row, col] = 3
            continue
        eps = 1e-7
        ts = _trace_one(
            kind, p, lo, n, cells, zlo, zhi,
            x + eps * nx, y + eps * ny, z + eps * nz, lx, ly, lz, ld, True, cut,
        )
        if ts > 0.0:
            mask[row, col] = 2
            continue
        mask[row, col] = 1
        # Histogram bins from the local vectors (float64); they agree with bins recomputed
        # from the stored float32 angles except within float32 rounding of a bin edge.
        kbi, kai = _onion_bins_xyz(xi, yi, zi)
        kbv, kav = _onion_bins_xyz(xv, yv, zv)
        onion_bin[row, col] = ((kbi * 13 + kai) * 13 + kbv) * 13 + kav
        hx = xi + xv
        hy = yi + yv
        hz = zi + zv
        # theta_h = acos(h_z / |h|), theta_d = acos(w_i . h / |h|), as atan2 forms.
        th_h = math.degrees(atan2_fast(math.sqrt(hx * hx + hy * hy), hz))
        cx = yi * hz - zi * hy
        cy = zi * hx - xi * hz
        cz = xi * hy - yi * hx
        th_d = math.degrees(
            atan2_fast(math.sqrt(cx * cx + cy * cy + cz * cz), xi * hx + yi * hy + zi * hz)
        )
        bh = min(int(th_h), 89)
        bd = min(int(th_d), 89)
        hd_bin[row, col] = bh * 90 + bd


@dataclass
class DirectionImage:
    """Per-pixel geometry of one rendered view (arrays (H, W) or (H, W, 3), world space).

    ``onion_bin`` (int32) is the flat 4D onion-slice bin of each lit pixel and ``hd_bin``
    (int32) its theta_h/theta_d bin (1 degree bins, ``90 * h + d``); both -1 elsewhere.
    """

    theta_i: np.ndarray
    phi_i: np.ndarray
    theta_v: np.ndarray
    phi_v: np.ndarray
    mask: np.ndarray
    light_distance: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    onion_bin: np.ndarray | None = None
    hd_bin: np.ndarray | None = None


def domain_half_size(kind: int, packed: np.ndarray) -> float:
    """Half edge (m) of the square that holds the surface's domain."""
    if kind == KIND_SPHERE:
        return float(packed[0]) * 1.0001
    if kind == KIND_BLOB:
        return float(packed[0]) * 1.21
    return 1.0


def jump_radius(kind: int, packed: np.ndarray) -> float:
    """Radius (m) of the circle where f jumps (surface3's m2 cut), or 0 when f is continuous."""
    if kind == KIND_SURFACE3:
        return float(packed[4])
    return 0.0


def _prepare(kind, packed, grid):
    """(half size, cell bounds, lowest and highest bound) of a surface's acceleration grid.

    The last few are kept (:func:`_prepare_cached`): a stack search renders one surface
    thousands of times from different scenes, and the bounds do not depend on the scene.
    """
    key = (int(kind), tuple(float(v) for v in np.asarray(packed, np.float64).ravel()),
           int(grid))
    return _prepare_cached(key)


@functools.lru_cache(maxsize=4)
def _prepare_cached(key):
    kind, packed, grid = key
    packed = np.array(packed, np.float64)
    # shared between calls: the kernels only read it (it stays writeable, as a read-only
    # array would be a second numba specialisation of every kernel)
    return _build_grid(kind, packed, grid)


def _build_grid(kind, packed, grid):
    half = domain_half_size(kind, packed)
    zmin, zmax, gmax, hmax = cell_bounds(kind, packed, half, grid)
    polar = pole_bounds(kind, packed, half, grid, zmin, zmax, gmax, hmax)
    finite = np.isfinite(zmin)
    # one (n, n, 6) array: the walk passes a single array per ray (reference counting is
    # per array argument), and a cell's bounds share a cache line
    cells = np.ascontiguousarray(
        np.concatenate([np.stack([zmin, zmax, gmax, hmax], axis=-1), polar], axis=-1))
    return half, cells, float(zmin[finite].min()), float(zmax[finite].max())


def trace_rays(kind, packed, origins, directions, tmax=1e3, grid=256, shadow=False):
    """Hit distances of arbitrary rays (for tests and tools); -1 where a ray misses.

    Parameters
    ----------
    origins, directions : ndarray of shape (N, 3)
        Ray origins (m) and unit directions.
    shadow : bool
        Stop at the first sign change without refining (occlusion query).

    Returns
    -------
    ndarray of shape (N,)
    """
    half, cells, zlo, zhi = _prepare(kind, packed, grid)
    params = kernel_params(packed)
    out = np.empty(len(origins))
    for k in range(len(origins)):
        o = origins[k]
        d = directions[k]
        out[k] = _trace_one(
            kind, params, -half, grid, cells, zlo, zhi, o[0], o[1], o[2],
            d[0], d[1], d[2], tmax, shadow, jump_radius(kind, packed),
        )
    return out


def render_directions(
    kind: int,
    packed: np.ndarray,
    camera: Camera,
    light: PointLight,
    width: int,
    height: int,
    tangent_field: str = "radial",
    grid: int = 256,
) -> DirectionImage:
    """Cast one primary ray per pixel and a shadow ray per hit; return per-pixel geometry.

    Parameters
    ----------
    kind, packed
        Surface kernel id and packed parameters
        (:func:`~brdfdiff.precompute.surfaces.resolve_surface_params`).
    camera, light
        The scene.
    width, height : int
        Image size in pixels.
    tangent_field : {"radial", "azimuthal", "fixed", "swirl"}
        Reference direction (e_r, e_phi, world +x, or e_r turned about z by
        ``SWIRL_TURN sin(2 pi SWIRL_FREQ x) sin(2 pi SWIRL_FREQ y)``) projected orthogonally
        onto the tangent plane, ``t ~ a - (a . n) n``, to give the local x axis.
    grid : int
        Cells per axis of the acceleration grid.

    Returns
    -------
    DirectionImage
        float32 angles in radians (phi in [0, 2 pi)), NaN where the ray misses; ``mask``
        uint8 with 0 background, 1 lit, 2 shadowed, 3 facing away from the light.
    """
    if tangent_field not in TANGENT_FIELDS:
        raise InvalidInput(f"tangent_field must be one of {', '.join(TANGENT_FIELDS)}")
    half, cells, zlo, zhi = _prepare(kind, packed, grid)
    plane_u, plane_v, right, up, forward = camera.image_plane(width, height)
    basis = np.stack([right, up, forward])
    cam = np.asarray(camera.position, float)
    lpos = np.asarray(light.position, float)
    shape = (height, width)
    f32 = np.float32
    th_i, ph_i, th_v, ph_v, ldist = (np.empty(shape, f32) for _ in range(5))
    pos, nrm, tan = (np.empty(shape + (3,), f32) for _ in range(3))
    mask = np.empty(shape, np.uint8)
    onion_bin = np.empty(shape, np.int32)
    hd_bin = np.empty(shape, np.int32)
    # Rows differ widely in cost (sky, grazing, shadowed): hand them out in small dynamic
    # chunks instead of one contiguous block per thread.
    previous = numba.set_parallel_chunksize(4)
    try:
        _render_kernel(
            kind, kernel_params(packed), -half, grid, cells, zlo, zhi,
            jump_radius(kind, packed), cam, plane_u, plane_v, basis, lpos,
            TANGENT_FIELDS[tangent_field],
            th_i, ph_i, th_v, ph_v, ldist, pos, nrm, tan, mask, onion_bin, hd_bin,
        )
    finally:
        numba.set_parallel_chunksize(previous)
    return DirectionImage(th_i, ph_i, th_v, ph_v, mask, ldist, pos, nrm, tan, onion_bin, hd_bin)

# every kernel above caches in brdfdiff's directory, not beside this file and without a
# process-wide NUMBA_CACHE_DIR (brdfdiff.precompute.kernel_cache)
from brdfdiff.precompute.kernel_cache import use_brdfdiff_cache  # noqa: E402

use_brdfdiff_cache(globals())
