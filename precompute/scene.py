"""Scene: a perspective pinhole camera and a point light, both placed in spherical coordinates.

Conventions (recorded in every table file, see ``tables/FORMAT.md``):

* World space is right-handed, z up, metres.  The surface is centred at the origin.
* A spherical position (r, theta, phi) is ``(r sin(theta) cos(phi), r sin(theta) sin(phi),
  r cos(theta))`` with theta from +z and phi from +x toward +y (degrees in the API).
* The camera looks at the origin.  Its up vector is world +z projected orthogonally onto the
  image plane (world +y when looking straight down).  The field of view (50 degrees by
  default, HFM16 Section 4) spans the image *height*; pixel centres sit at
  ``(col + 0.5, row + 0.5)``, row 0 is the top row, column 0 the left column.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from brdfdiff.errors import InvalidInput

__all__ = ["Camera", "PointLight", "Scene", "spherical_to_cartesian", "SCENE_RANGES"]

#: Allowed ranges of the six scene parameters (HFM16 Section 4), degrees and metres.
SCENE_RANGES = {
    "rv": (0.3, 0.8),
    "theta_v": (0.0, 89.0),
    "phi_v": (0.0, 360.0),
    "ri": (1.0, 12.0),
    "theta_i": (0.0, 89.0),
    "phi_i": (0.0, 360.0),
}


def spherical_to_cartesian(r: float, theta_deg: float, phi_deg: float) -> np.ndarray:
    """Point at distance ``r`` (m), polar angle ``theta_deg`` from +z, azimuth ``phi_deg``.

    Returns
    -------
    ndarray of shape (3,)
    """
    t = math.radians(theta_deg)
    p = math.radians(phi_deg)
    return np.array([r * math.sin(t) * math.cos(p), r * math.sin(t) * math.sin(p), r * math.cos(t)])


@dataclass(frozen=True)
class Camera:
    """Perspective camera at ``position`` looking at ``look_at``."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fov_deg: float = 50.0
    fov_axis: str = "vertical"

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit vectors (right, up, forward) of the image plane, world space."""
        pos = np.asarray(self.position, float)
        forward = np.asarray(self.look_at, float) - pos
        forward /= np.linalg.norm(forward)
        world_up = np.array([0.0, 0.0, 1.0])
        if abs(forward @ world_up) > 1.0 - 1e-9:
            world_up = np.array([0.0, 1.0, 0.0])
        right = np.cross(forward, world_up)
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        return right, up, forward

    def up_vector(self) -> list[float]:
        return [float(v) for v in self.basis()[1]]

    def image_plane(self, width: int, height: int):
        """Pixel-centre offsets on the image plane at unit distance.

        Returns
        -------
        u : ndarray of shape (width,)
            Offsets along ``right`` of the column centres.
        v : ndarray of shape (height,)
            Offsets along ``up`` of the row centres (row 0 at the top).
        right, up, forward : ndarray of shape (3,)
            The camera basis (:meth:`basis`).

        The ray through pixel (row, col) is ``normalize(forward + u[col] right + v[row] up)``.
        """
        right, up, forward = self.basis()
        tan_half = math.tan(math.radians(self.fov_deg) / 2.0)
        if self.fov_axis == "vertical":
            sy = tan_half
            sx = tan_half * width / height
        else:
            sx = tan_half
            sy = tan_half * height / width
        u = (2.0 * (np.arange(width) + 0.5) / width - 1.0) * sx
        v = (1.0 - 2.0 * (np.arange(height) + 0.5) / height) * sy
        return u, v, right, up, forward

    def ray_directions(self, width: int, height: int) -> np.ndarray:
        """Unit ray directions through the pixel centres.

        Returns
        -------
        ndarray of shape (height, width, 3), float64
        """
        u, v, right, up, forward = self.image_plane(width, height)
        d = forward[None, None, :] + u[None, :, None] * right + v[:, None, None] * up
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return d

    def to_json(self) -> dict:
        return {
            "position": [float(v) for v in self.position],
            "look_at": [float(v) for v in self.look_at],
            "up": self.up_vector(),
            "fov_deg": float(self.fov_deg),
            "fov_axis": self.fov_axis,
            "pixel_centers": "(col + 0.5, row + 0.5); row 0 at the top",
            "handedness": "right-handed world, z up; image x = right, image y = up",
        }


@dataclass(frozen=True)
class PointLight:
    """Isotropic point light of radiant intensity ``intensity`` (W/sr) at ``position`` (m)."""

    position: tuple[float, float, float]
    intensity: float = 1.0

    def to_json(self) -> dict:
        return {"position": [float(v) for v in self.position], "intensity": float(self.intensity)}


@dataclass(frozen=True)
class Scene:
    """The six scene parameters of HFM16 Section 4 (metres, degrees)."""

    rv: float
    theta_v: float
    phi_v: float
    ri: float
    theta_i: float
    phi_i: float

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first parameter outside :data:`SCENE_RANGES`."""
        for name, (lo, hi) in SCENE_RANGES.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise InvalidInput(f"scene parameter {name}={value:g} outside [{lo:g}, {hi:g}]")

    def camera(self, fov_deg: float = 50.0) -> Camera:
        pos = spherical_to_cartesian(self.rv, self.theta_v, self.phi_v)
        return Camera(tuple(float(v) for v in pos), fov_deg=fov_deg)

    def light(self) -> PointLight:
        pos = spherical_to_cartesian(self.ri, self.theta_i, self.phi_i)
        return PointLight(tuple(float(v) for v in pos))

    def to_json(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}
