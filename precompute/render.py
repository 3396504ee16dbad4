"""Per-pixel geometry of one view of an analytic height field: the renderer of direction
tables.

One primary ray per pixel and a shadow ray per hit are cast by the exact walk of
:mod:`brdfdiff.precompute.tracing` (over the cell bounds of :mod:`brdfdiff.precompute.bounds`);
each hit gets its local frame (:mod:`brdfdiff.precompute.frames`: normal, tangent field), the
local angles of the light and view directions, and its onion-slice and theta_h/theta_d bins
(:mod:`brdfdiff.precompute.coverage`).  Everything here is numerical: arrays in, arrays out, no
I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.kernel_cache import kernel

from .coverage import onion_bins_xyz
from .frames import (
    TANGENT_FIELDS,
    half_diff_xyz,
    local_angles_xyz,
    tangent_frame,
)
from .scene import Camera, PointLight
from .surfaces import height_and_gradient, kernel_params
from .tracing import jump_radius, prepare_grid, trace_one

__all__ = ["DirectionImage", "render_directions", "RENDERER_VERSION"]

#: Version of the ray caster's results, stored in every table (``renderer_version``); a table
#: store rebuilds tables written by another version.  2: rigorous bounds at surface1's pole.
#: 3: a hit on the steep rim of HS (r -> k, slope -> infinity) keeps the surface's normal;
#: the vertical-wall normal is only for a hit on surface3's jump circle.
RENDERER_VERSION = 3


@kernel(parallel=True)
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


@kernel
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
        t = trace_one(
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
        tx, ty, tz = tangent_frame(tangent_field, x, y, nx, ny, nz)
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
        a_ti, a_pi, xi, yi, zi = local_angles_xyz(lx, ly, lz, tx, ty, tz, bx, by, bz, nx, ny, nz)
        a_tv, a_pv, xv, yv, zv = local_angles_xyz(vx, vy, vz, tx, ty, tz, bx, by, bz, nx, ny, nz)
        th_i[row, col] = a_ti
        ph_i[row, col] = a_pi
        th_v[row, col] = a_tv
        ph_v[row, col] = a_pv
        ldist[row, col] = ld
        if lx * nx + ly * ny + lz * nz <= 0.0:
            mask[row, col] = 3
            continue
        eps = 1e-7
        ts = trace_one(
            kind, p, lo, n, cells, zlo, zhi,
            x + eps * nx, y + eps * ny, z + eps * nz, lx, ly, lz, ld, True, cut,
        )
        if ts > 0.0:
            mask[row, col] = 2
            continue
        mask[row, col] = 1
        # Histogram bins from the local vectors (float64); they agree with bins recomputed
        # from the stored float32 angles except within float32 rounding of a bin edge.
        kbi, kai = onion_bins_xyz(xi, yi, zi)
        kbv, kav = onion_bins_xyz(xv, yv, zv)
        onion_bin[row, col] = ((kbi * 13 + kai) * 13 + kbv) * 13 + kav
        th_h, th_d = half_diff_xyz(xi, yi, zi, xv, yv, zv)
        th_h = math.degrees(th_h)
        th_d = math.degrees(th_d)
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
    half, cells, zlo, zhi = prepare_grid(kind, packed, grid)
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
