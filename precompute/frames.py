"""Local shading frames and spherical angles of the light and view directions.

Local frame (``tables/FORMAT.md``): z = surface normal n, x = tangent t, y = n x t.
theta is measured from n, ``phi = atan2(y, x)`` wrapped to [0, 2 pi).
"""

from __future__ import annotations

import numpy as np

__all__ = ["to_local", "direction_angles", "local_angles", "angles_to_local"]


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
