"""Bounds of an analytic height field over the cells of the ray caster's grid.

For each of the N x N cells we store a bound ``[zmin, zmax]`` of ``f``, a bound ``G`` of
``|grad f|`` and a second-derivative bound, all from a dense sub-sampling of the cell widened by
a Lipschitz margin (:func:`cell_bounds`), and, at surface1's pole, rigorous polar bounds
(:func:`pole_bounds`).  The walk in :mod:`brdfdiff.precompute.tracing` skips a cell whose
bound a ray passes above and steps by ``|g| / (|d_z| + |d_xy| G)`` inside one (Lipschitz
stepping, Hart 1996).  Numerical only: arrays in, arrays out.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from brdfdiff.infra.kernel_cache import kernel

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

__all__ = ["cell_bounds", "pole_bounds", "singular_annulus", "SUBSAMPLES", "RIM_HMAX"]

SUBSAMPLES = 3  # samples per cell edge used for the cell bounds
_SAFETY = 1.5  # factor on sampled gradient bounds
#: Second-derivative bound that marks a cell meeting a vertical tangent (a hemisphere rim):
#: no finite bound holds there, so steps are Lipschitz only and not trusted past the cell.
RIM_HMAX = 1e12


@kernel(parallel=True)
def _cell_bounds_kernel(kind, p, lo, size, n, sub, sing_lo, sing_hi, zmin, zmax, gmax, hmax):
    # The parallel loop only hands out rows: its body is one call, so numba's parfor passes
    # (whose cost grows with the size of the loop body) see a few statements, and the row
    # kernel is compiled by the ordinary pipeline (same arithmetic, same results).  The index
    # is cast because parfors type it uint64 in the gufunc and int64 before: one
    # specialisation of the row kernel instead of two.
    for i in numba.prange(n):
        _cell_bounds_row(np.int64(i), kind, p, lo, size, n, sub, sing_lo, sing_hi,
                         zmin, zmax, gmax, hmax)


@kernel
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
        hmax[i, j] = RIM_HMAX if rim else 2.0 * _SAFETY * hm + 1e-2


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
        kind, kernel_params(packed), -half_size, 2 * half_size, n, SUBSAMPLES,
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
    zs_lo = zmin + (gmax - g_out) * (h / SUBSAMPLES) * 0.7072  # undo the sampled margin ...
    zs_hi = zmax - (gmax - g_out) * (h / SUBSAMPLES) * 0.7072  # ... and apply G = g_out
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
    margin = 2.0 * g_wave * (h / SUBSAMPLES) * 0.7072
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
