"""Local shading frames and spherical angles of the light and view directions.

Local frame (``tables/FORMAT.md``): z = surface normal n, x = tangent t, y = n x t.
theta is measured from n, ``phi = atan2(y, x)`` wrapped to [0, 2 pi).

This module is the one home of the per-pixel frame: the tangent fields (:data:`TANGENT_FIELDS`,
:func:`tangent_frame`), the local angles of a direction (:func:`local_angles_xyz` in the
renderer's kernels, :func:`direction_angles` on arrays) and the half/difference angles of a
direction pair (Rusinkiewicz 1998; :func:`half_diff_xyz`, :func:`half_diff_angles`).
"""

from __future__ import annotations

import math

import numpy as np

from brdfdiff.infra.fastmath import atan2_fast
from brdfdiff.infra.kernel_cache import kernel

__all__ = ["to_local", "direction_angles", "local_angles", "angles_to_local", "TANGENT_FIELDS",
           "SWIRL_TURN", "SWIRL_FREQ", "tangent_frame", "local_angles_xyz", "half_diff_xyz",
           "half_diff_angles"]

#: Tangent fields: radial/azimuthal reference directions, world +x, or the swirl (the radial
#: direction turned by a closed-form angle field), projected on the tangent plane.
TANGENT_FIELDS = {"radial": 0, "azimuthal": 1, "fixed": 2, "swirl": 3}

#: Swirl field: the reference direction has azimuth ``phi + SWIRL_TURN sin(2 pi SWIRL_FREQ x)
#: sin(2 pi SWIRL_FREQ y)`` (radians; frequency in cycles/m), like the overlapping brushed
#: circles of an engine-turned metal finish.
SWIRL_TURN = math.pi
SWIRL_FREQ = 20.0


def to_local(v: np.ndarray, normal: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """Express world vectors in the local frame (t, n x t, n).

    Parameters
    ----------
    v, normal, tangent : ndarray of shape (..., 3)
        World vectors; ``normal`` and ``tangent`` orthonormal.

    Returns
    -------
    ndarray of shape (..., 3)
    """
    bitangent = np.cross(normal, tangent)
    return np.stack(
        [np.sum(v * tangent, -1), np.sum(v * bitangent, -1), np.sum(v * normal, -1)], axis=-1
    )


def direction_angles(local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta, phi) in radians of local unit vectors, phi in [0, 2 pi)."""
    theta = np.arccos(np.clip(local[..., 2], -1.0, 1.0))
    phi = np.mod(np.arctan2(local[..., 1], local[..., 0]), 2 * np.pi)
    # mod can return exactly 2 pi for tiny negative inputs in floating point.
    phi = np.where(phi >= 2 * np.pi, 0.0, phi)
    return theta, phi


def angles_to_local(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) in the local frame from (theta, phi) in radians."""
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def local_angles(position, normal, tangent, camera_position, light_position):
    """Local light and view angles and the light distance at each surface point.

    Parameters
    ----------
    position, normal, tangent : ndarray of shape (H, W, 3)
        Surface points (m) and their frames; NaN where there is no surface.
    camera_position, light_position : array_like of shape (3,)
        World positions (m).

    Returns
    -------
    theta_i, phi_i, theta_v, phi_v : ndarray of shape (H, W)
        Radians; NaN where there is no surface.
    light_distance : ndarray of shape (H, W)
        Distance to the light (m).
    """
    to_light = np.asarray(light_position, float) - position
    dist = np.linalg.norm(to_light, axis=-1)
    wi = to_light / dist[..., None]
    to_cam = np.asarray(camera_position, float) - position
    wo = to_cam / np.linalg.norm(to_cam, axis=-1, keepdims=True)
    th_i, ph_i = direction_angles(to_local(wi, normal, tangent))
    th_v, ph_v = direction_angles(to_local(wo, normal, tangent))
    return th_i, ph_i, th_v, ph_v, dist


@kernel(inline="always")
def tangent_frame(tangent_field, x, y, nx, ny, nz):
    """Unit tangent (x axis of the local frame) at the surface point (x, y) with unit normal
    (nx, ny, nz): the reference direction of ``tangent_field`` (:data:`TANGENT_FIELDS`: e_r,
    e_phi, world +x, or e_r turned by the swirl angle) projected orthogonally on the tangent
    plane, ``t ~ a - (a . n) n``; the other horizontal axis where ``a`` is parallel to n.
    """
    r = math.sqrt(x * x + y * y)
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
    return tx / tl, ty / tl, tz / tl


@kernel(inline="always")
def local_angles_xyz(vx, vy, vz, tx, ty, tz, bx, by, bz, nx, ny, nz):
    """theta, phi (radians, phi in [0, 2 pi)) and the local (x, y, z) of a world unit vector
    in the frame (t, b, n); the scalar form of :func:`to_local` and :func:`direction_angles`."""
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


@kernel(inline="always")
def half_diff_xyz(xi, yi, zi, xv, yv, zv):
    """theta_h and theta_d (radians) of two local unit vectors (Rusinkiewicz 1998):
    ``theta_h = acos(h_z / |h|)``, ``theta_d = acos(w_i . h / |h|)`` with ``h = w_i + w_v``,
    in their atan2 forms (accurate near 0 and 90 degrees)."""
    hx = xi + xv
    hy = yi + yv
    hz = zi + zv
    theta_h = atan2_fast(math.sqrt(hx * hx + hy * hy), hz)
    cx = yi * hz - zi * hy
    cy = zi * hx - xi * hz
    cz = xi * hy - yi * hx
    theta_d = atan2_fast(math.sqrt(cx * cx + cy * cy + cz * cz), xi * hx + yi * hy + zi * hz)
    return theta_h, theta_d


@kernel
def _half_diff_loop(ti, pi_, tv, pv, theta_h, theta_d):
    for k in range(ti.shape[0]):
        sti = math.sin(ti[k])
        stv = math.sin(tv[k])
        theta_h[k], theta_d[k] = half_diff_xyz(
            sti * math.cos(pi_[k]), sti * math.sin(pi_[k]), math.cos(ti[k]),
            stv * math.cos(pv[k]), stv * math.sin(pv[k]), math.cos(tv[k]))


def half_diff_angles(theta_i, phi_i, theta_v, phi_v) -> tuple[np.ndarray, np.ndarray]:
    """theta_h and theta_d (radians) of direction pairs (Rusinkiewicz 1998), by
    :func:`half_diff_xyz`.

    Parameters
    ----------
    theta_i, phi_i, theta_v, phi_v : array_like, broadcastable
        Local angles (radians).

    Returns
    -------
    theta_h, theta_d : ndarray of the broadcast shape, float64
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, np.float64) for a in
                                   (theta_i, phi_i, theta_v, phi_v)))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a).reshape(-1) for a in arrays]
    theta_h = np.empty(flat[0].size)
    theta_d = np.empty(flat[0].size)
    _half_diff_loop(*flat, theta_h, theta_d)
    return theta_h.reshape(shape), theta_d.reshape(shape)
