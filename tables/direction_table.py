"""What a direction table is in memory: its :class:`Recipe` (surface, parameters, scene, size,
tangent field) and the :class:`DirectionTable` built from it (per-pixel directions and coverage).

The contract between the offline stage, which builds tables
(:func:`brdfdiff.precompute.build.build_table`), and everything that reads them
(:mod:`brdfdiff.tables.schema`, :mod:`brdfdiff.tables.stackfile`, the engine).  No I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.precompute.frames import TANGENT_FIELDS
from brdfdiff.precompute.render import DirectionImage
from brdfdiff.precompute.scene import Scene
from brdfdiff.precompute.surfaces import resolve_surface_params, surface_spec

__all__ = ["Recipe", "DirectionTable", "MAX_PIXELS"]

#: Largest accepted image (pixels), 4096 x 4096.
MAX_PIXELS = 4096 * 4096


@dataclass(frozen=True)
class Recipe:
    """Everything needed to rebuild a table: surface, parameters, scene, size, tangent field."""

    name: str
    surface: str
    surface_params: dict
    scene: Scene
    width: int = 640
    height: int = 480
    tangent_field: str = "radial"
    fov_deg: float = 50.0
    description: str = ""

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first bad field."""
        surface_spec(self.surface)
        resolve_surface_params(self.surface, self.surface_params)
        self.scene.validate()
        for label, v in (("width", self.width), ("height", self.height)):
            if not isinstance(v, int | np.integer) or v <= 0:
                raise InvalidInput(f"{label} must be a positive integer, got {v!r}")
        if self.width * self.height > MAX_PIXELS:
            raise InvalidInput(f"image {self.width}x{self.height} exceeds {MAX_PIXELS} pixels")
        if self.tangent_field not in TANGENT_FIELDS:
            raise InvalidInput(
                f"tangent_field {self.tangent_field!r} not one of {', '.join(TANGENT_FIELDS)}"
            )
        if not (math.isfinite(self.fov_deg) and 1.0 <= self.fov_deg <= 120.0):
            raise InvalidInput(f"fov_deg={self.fov_deg} outside [1, 120]")

    def with_size(self, width: int, height: int) -> Recipe:
        return Recipe(
            self.name, self.surface, dict(self.surface_params), self.scene, width, height,
            self.tangent_field, self.fov_deg, self.description,
        )

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "description": self.description,
            "surface": self.surface,
            "surface_params": dict(self.surface_params),
            "scene": self.scene.to_json(),
            "width": self.width,
            "height": self.height,
            "tangent_field": self.tangent_field,
            "fov_deg": self.fov_deg,
        }

    @classmethod
    def from_json(cls, data: dict) -> Recipe:
        try:
            scene = Scene(**{k: float(v) for k, v in data["scene"].items()})
            recipe = cls(
                name=str(data["name"]),
                surface=str(data["surface"]),
                surface_params=dict(data.get("surface_params", {})),
                scene=scene,
                width=int(data.get("width", 640)),
                height=int(data.get("height", 480)),
                tangent_field=str(data.get("tangent_field", "radial")),
                fov_deg=float(data.get("fov_deg", 50.0)),
                description=str(data.get("description", "")),
            )
        except (KeyError, TypeError) as exc:
            raise InvalidInput(f"recipe is missing or has a malformed field: {exc}") from None
        return recipe


@dataclass
class DirectionTable:
    """A direction table in memory: the per-pixel geometry plus its metadata."""

    recipe: Recipe
    image: DirectionImage
    surface_params: dict
    camera: dict
    light: dict
    coverage_4d: float
    dark_fraction: float
    onion_histogram: np.ndarray
    half_diff_histogram: np.ndarray
    extra_attrs: dict = field(default_factory=dict)
    iso_histogram: np.ndarray | None = None  # (13, 13, 13): cells of the isotropic domain
    coverage_iso: float | None = None  # occupied share of its 1,183 cells

    @property
    def width(self) -> int:
        return self.image.mask.shape[1]

    @property
    def height(self) -> int:
        return self.image.mask.shape[0]
