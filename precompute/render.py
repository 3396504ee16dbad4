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

import math
from dataclasses import dataclass

import numba
import numpy as np

from .scene import Camera, PointLight
from .surfaces import KIND_BLOB, KIND_SPHERE, height_and_gradient

__all__ = ["DirectionImage", "render_directions", "cell_bounds", "trace_rays", "TANGENT_FIELDS"]

#: Tangent fields: radial/azimuthal reference directions or world +x, projected on the plane.
TANGENT_FIELDS = {"radial": 0, "azimuthal": 1, "fixed": 2}

_SUBSAMPLES = 4  # samples per cell edge used for the cell bounds
_SAFETY = 1.5  # factor on sampled gradient bounds
_NEWTON_EPS = 1e-4  # g below which a Newton bracket is tried (m)
_MAX_STEPS = 200_000  # per ray, guards singular points (surface1's pole)


@numba.njit(cache=True, parallel=True)
def _cell_bounds_kernel(kind, p, lo, size, n, sub, zmin, zmax, gmax):
    h = size / n
    hs = h / sub
    for i in numba.prange(n):
        for j in range(n):
            fmin = np.inf
            fmax = -np.inf
            gm = 0.0
            for a in range(sub + 1):
                x = lo + i * h + a * hs
                for b in range(sub + 1):
                    y = lo + j * h + b * hs
                    f, fx, fy, inside = height_and_gradient(kind, p, x, y)
                    if inside:
                        if f < fmin:
                            fmin = f
                        if f > fmax:
                            fmax = f
                        g = math.sqrt(fx * fx + fy * fy)
                        if g > gm:
                            gm = g
            if fmax < fmin:  # no sample inside: probe the cell centre region once more
                zmin[i, j] = np.inf
                zmax[i, j] = -np.inf
                gmax[i, j] = 0.0
            else:
                g_bound = _SAFETY * gm + 1e-3
                margin = g_bound * hs * 0.7072 + 1e-6
                zmin[i, j] = fmin - margin
                zmax[i, j] = fmax + margin
                gmax[i, j] = g_bound


def cell_bounds(kind: int, packed: np.ndarray, half_size: float, n: int):
    """Per-cell bounds of height and gradient magnitude over ``[-half_size, half_size]^2``.

    Bounds come from ``(sub + 1)^2`` samples per cell: ``G`` is 1.5 times the largest sampled
    ``|grad f|`` (plus 1e-3), and the height bound is widened by ``G`` times half a sub-cell
    diagonal.  Cells holding no domain sample are marked empty (``zmin = +inf``).

    Returns
    -------
    zmin, zmax, gmax : ndarray of shape (n, n)
        Indexed ``[ix, iy]`` (x index first).
    """
    zmin = np.empty((n, n))
    zmax = np.empty((n, n))
    gmax = np.empty((n, n))
    _cell_bounds_kernel(kind, packed, -half_size, 2 * half_size, n, _SUBSAMPLES, zmin, zmax, gmax)
    return zmin, zmax, gmax


@numba.njit(cache=True, inline="always")
def _g(kind, p, ox, oy, oz, dx, dy, dz, t):
    f, fx, fy, inside = height_and_gradient(kind, p, ox + t * dx, oy + t * dy)
    g = oz + t * dz - f
    dg = dz - fx * dx - fy * dy
    return g, dg, inside


@numba.njit(cache=True)
def _refine(kind, p, ox, oy, oz, dx, dy, dz, a, b):
    """Root of g in [a, b] with g(a) > 0 >= g(b): safeguarded Newton-bisection."""
    t = 0.5 * (a + b)
    for _ in range(200):
        g, dg, inside = _g(kind, p, ox, oy, oz, dx, dy, dz, t)
        if not inside:
            g = 1.0
        if g > 0.0:
            a = t
        else:
            b = t
        if b - a < 1e-10:
            break
        tn = t - g / dg if dg != 0.0 else 0.5 * (a + b)
        if tn <= a or tn >= b or not inside:
            tn = 0.5 * (a + b)
        t = tn
    return b


@numba.njit(cache=True)
def _trace_one(kind, p, lo, n, zmin, zmax, gmax, zlo, zhi, ox, oy, oz, dx, dy, dz, tmax, shadow):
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
    # State: the last point known to be above the surface inside the domain.
    have_above = False
    t_above = 0.0
    steps = 0
    tc = t0
    while tc < t1 and 0 <= ix < n and 0 <= iy < n:
        tcell_end = min(tnx, tny, t1)
        cmin = zmin[ix, iy]
        cmax = zmax[ix, iy]
        if cmin <= cmax:
            za = oz + tc * dz
            zb = oz + tcell_end * dz
            zlow = min(za, zb)
            if zlow > cmax:
                # Entirely above the surface in this cell: g > 0 on the whole segment.
                have_above = True
                t_above = tcell_end
            else:
                k = adz + hxy * gmax[ix, iy]
                t = tc
                while True:
                    steps += 1
                    if steps > _MAX_STEPS:
                        return -1.0
                    g, dg, inside = _g(kind, p, ox, oy, oz, dx, dy, dz, t)
                    if inside:
                        if g <= 0.0:
                            if have_above:
                                if shadow:
                                    return t
                                return _refine(kind, p, ox, oy, oz, dx, dy, dz, t_above, t)
                            step = -g / k
                        else:
                            have_above = True
                            t_above = t
                            if g < _NEWTON_EPS and dg < 0.0:
                                tn = t + 1.5 * g / (-dg)
                                if tn <= tcell_end:
                                    gn, dgn, insn = _g(kind, p, ox, oy, oz, dx, dy, dz, tn)
                                    if insn and gn <= 0.0:
                                        if shadow:
                                            return tn
                                        return _refine(kind, p, ox, oy, oz, dx, dy, dz, t, tn)
                            step = g / k
                        # Above the cell bound for the rest of the cell: skip it.
                        if dz >= 0.0 and oz + t * dz > cmax and g > 0.0:
                            have_above = True
                            t_above = tcell_end
                            break
                    else:
                        have_above = False
                        step = h / _SUBSAMPLES / max(hxy, 1e-12)
                    step = max(step, 1e-9)
                    if t + step >= tcell_end:
                        if inside and g > 0.0:
                            have_above = True
                            t_above = tcell_end
                        break
                    t += step
        else:
            have_above = False
        tc = tcell_end
        if tnx < tny:
            ix += stepx
            tnx += tdx
        else:
            iy += stepy
            tny += tdy
    return -1.0


@numba.njit(cache=True, parallel=True)
def _render_kernel(
    kind, p, lo, n, zmin, zmax, gmax, zlo, zhi, cam, dirs, light, tangent_field,
    hit_t, pos, nrm, tan, mask,
):
    hgt, wid = dirs.shape[0], dirs.shape[1]
    for row in numba.prange(hgt):
        for col in range(wid):
            dx = dirs[row, col, 0]
            dy = dirs[row, col, 1]
            dz = dirs[row, col, 2]
            t = _trace_one(
                kind, p, lo, n, zmin, zmax, gmax, zlo, zhi, cam[0], cam[1], cam[2], dx, dy, dz,
                1e3, False,
            )
            hit_t[row, col] = t
            if t < 0.0:
                mask[row, col] = 0
                continue
            x = cam[0] + t * dx
            y = cam[1] + t * dy
            f, fx, fy, inside = height_and_gradient(kind, p, x, y)
            z = f  # the point on the surface (|ray z - f| < 1e-10 |g'|)
            pos[row, col, 0] = x
            pos[row, col, 1] = y
            pos[row, col, 2] = z
            inv = 1.0 / math.sqrt(fx * fx + fy * fy + 1.0)
            nx = -fx * inv
            ny = -fy * inv
            nz = inv
            nrm[row, col, 0] = nx
            nrm[row, col, 1] = ny
            nrm[row, col, 2] = nz
            # Tangent: reference direction projected orthogonally onto the tangent plane.
            r = math.sqrt(x * x + y * y)
            if tangent_field == 2 or r < 1e-12:
                ax, ay = 1.0, 0.0
            elif tangent_field == 0:
                ax, ay = x / r, y / r
            else:
                ax, ay = -y / r, x / r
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
            tan[row, col, 0] = tx / tl
            tan[row, col, 1] = ty / tl
            tan[row, col, 2] = tz / tl
            lx = light[0] - x
            ly = light[1] - y
            lz = light[2] - z
            ld = math.sqrt(lx * lx + ly * ly + lz * lz)
            lx /= ld
            ly /= ld
            lz /= ld
            if lx * nx + ly * ny + lz * nz <= 0.0:
                mask[row, col] = 3
                continue
            eps = 1e-7
            ts = _trace_one(
                kind, p, lo, n, zmin, zmax, gmax, zlo, zhi,
                x + eps * nx, y + eps * ny, z + eps * nz, lx, ly, lz, ld, True,
            )
            mask[row, col] = 2 if ts > 0.0 else 1


@dataclass
class DirectionImage:
    """Per-pixel geometry of one rendered view (all arrays (H, W) or (H, W, 3), world space)."""

    theta_i: np.ndarray
    phi_i: np.ndarray
    theta_v: np.ndarray
    phi_v: np.ndarray
    mask: np.ndarray
    light_distance: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray


def domain_half_size(kind: int, packed: np.ndarray) -> float:
    """Half edge (m) of the square that holds the surface's domain."""
    if kind == KIND_SPHERE:
        return float(packed[0]) * 1.0001
    if kind == KIND_BLOB:
        return float(packed[0]) * 1.21
    return 1.0


def trace_rays(kind, packed, origins, directions, tmax=1e3, grid=256):
    """Hit distances of arbitrary rays (for tests and tools); -1 where a ray misses.

    Parameters
    ----------
    origins, directions : ndarray of shape (N, 3)
        Ray origins (m) and unit directions.

    Returns
    -------
    ndarray of shape (N,)
    """
    half = domain_half_size(kind, packed)
    zmin, zmax, gmax = cell_bounds(kind, packed, half, grid)
    finite = np.isfinite(zmin)
    zlo = float(zmin[finite].min())
    zhi = float(zmax[finite].max())
    out = np.empty(len(origins))
    for k in range(len(origins)):
        o = origins[k]
        d = directions[k]
        out[k] = _trace_one(
            kind, packed, -half, grid, zmin, zmax, gmax, zlo, zhi, o[0], o[1], o[2],
            d[0], d[1], d[2], tmax, False,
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
        Surface kernel id and packed parameters (:func:`~precompute.surfaces.resolve_surface_params`).
    camera, light
        The scene.
    width, height : int
        Image size in pixels.
    tangent_field : {"radial", "azimuthal", "fixed"}
        Reference direction projected onto the tangent plane to give the local x axis.
    grid : int
        Cells per axis of the acceleration grid.

    Returns
    -------
    DirectionImage
        Angles in radians (phi in [0, 2 pi)), NaN where the ray misses; ``mask`` uint8 with
        0 background, 1 lit, 2 shadowed, 3 facing away from the light.
    """
    if tangent_field not in TANGENT_FIELDS:
        raise ValueError(f"tangent_field must be one of {', '.join(TANGENT_FIELDS)}")
    half = domain_half_size(kind, packed)
    zmin, zmax, gmax = cell_bounds(kind, packed, half, grid)
    finite = np.isfinite(zmin)
    zlo = float(zmin[finite].min())
    zhi = float(zmax[finite].max())
    dirs = camera.ray_directions(width, height)
    cam = np.asarray(camera.position, float)
    lpos = np.asarray(light.position, float)
    hit_t = np.empty((height, width))
    pos = np.full((height, width, 3), np.nan)
    nrm = np.full((height, width, 3), np.nan)
    tan = np.full((height, width, 3), np.nan)
    mask = np.zeros((height, width), np.uint8)
    _render_kernel(
        kind, packed, -half, grid, zmin, zmax, gmax, zlo, zhi, cam, dirs, lpos,
        TANGENT_FIELDS[tangent_field], hit_t, pos, nrm, tan, mask,
    )
    from .frames import local_angles

    th_i, ph_i, th_v, ph_v, dist = local_angles(pos, nrm, tan, cam, lpos)
    return DirectionImage(
        theta_i=th_i.astype(np.float32),
        phi_i=ph_i.astype(np.float32),
        theta_v=th_v.astype(np.float32),
        phi_v=ph_v.astype(np.float32),
        mask=mask,
        light_distance=dist.astype(np.float32),
        position=pos.astype(np.float32),
        normal=nrm.astype(np.float32),
        tangent=tan.astype(np.float32),
    )
