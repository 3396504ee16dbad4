"""Exact ray casting of an analytic height field: the cell walk, the root refinement and the
acceleration grid.

A ray ``o + t d`` meets the surface where ``g(t) = o_z + t d_z - f(o_x + t d_x, o_y + t d_y)``
changes sign from positive (above) to non-positive inside the surface's domain.  The ray walks
the cells of the grid in order (2D DDA, Amanatides & Woo 1987) with the bounds of
:mod:`brdfdiff.precompute.bounds`.  A cell whose bound the ray passes above is skipped whole.
Inside a candidate cell the ray advances by ``|g| / K`` with ``K = |d_z| + |d_xy| G``: over such
a step ``g`` cannot reach zero, so no root is skipped (Lipschitz stepping, Hart 1996), however
thin the feature.  When ``g`` is small a Newton step proposes a bracket; the bracket is then
refined by safeguarded Newton-bisection (Press et al., *Numerical Recipes*, ``rtsafe``) to a
width of ``1e-10`` m along the ray, so the hit point lies within 1e-10 m of a root of ``g``.

Shadow rays use the same walk from the hit point toward the light and stop at the first sign
change.  Numerical only: arrays in, arrays out.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from brdfdiff.infra.kernel_cache import kernel

from .bounds import RIM_HMAX, SUBSAMPLES, cell_bounds, pole_bounds
from .surfaces import (
    KIND_BLOB,
    KIND_SPHERE,
    KIND_SURFACE3,
    height_and_gradient,
    kernel_params,
)

__all__ = ["trace_one", "trace_rays", "prepare_grid", "domain_half_size", "jump_radius"]

_NEWTON_EPS = 1e-4  # g below which a Newton bracket is tried (m)
_MAX_STEPS = 200_000  # per ray, guards singular points (surface1's pole)


@kernel(inline="always")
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


@kernel(inline="always")
def _g(kind, p, ox, oy, oz, dx, dy, dz, t):
    f, fx, fy, inside = height_and_gradient(kind, p, ox + t * dx, oy + t * dy)
    g = oz + t * dz - f
    dg = dz - fx * dx - fy * dy
    return g, dg, inside


@kernel(inline="always")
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


@kernel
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


@kernel(inline="always")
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


@kernel(inline="always")
def _dda_axis(o, d, lo, h, i):
    """One axis of the cell walk's set-up (Amanatides & Woo 1987) for a ray ``o + t d`` in
    cell ``i`` of the grid starting at ``lo`` with cells of ``h``: the step (-1, 0, 1), the
    ``t`` between two crossings and the ``t`` of the next crossing."""
    if d > 0:
        return 1, h / d, (lo + (i + 1) * h - o) / d
    if d < 0:
        return -1, -h / d, (lo + i * h - o) / d
    return 0, np.inf, np.inf


@kernel
def trace_one(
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
    stepx, tdx, tnx = _dda_axis(ox, dx, lo, h, ix)
    stepy, tdy, tny = _dda_axis(oy, dy, lo, h, iy)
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
                        step = h / SUBSAMPLES / max(hxy, 1e-12)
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
                        if inside and g > 0.0 and cells[ix, iy, 3] < RIM_HMAX:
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


def prepare_grid(kind, packed, grid):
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
    half, cells, zlo, zhi = prepare_grid(kind, packed, grid)
    params = kernel_params(packed)
    out = np.empty(len(origins))
    for k in range(len(origins)):
        o = origins[k]
        d = directions[k]
        out[k] = trace_one(
            kind, params, -half, grid, cells, zlo, zhi, o[0], o[1], o[2],
            d[0], d[1], d[2], tmax, shadow, jump_radius(kind, packed),
        )
    return out
