"""From a recipe (surface, parameters, scene) to a direction table in memory.  No I/O."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .coverage import (
    N_ISO_CELLS,
    N_NODES,
    coverage_4d,
    dark_fraction,
    half_diff_histogram,
    lit_iso_histogram,
    onion_histogram,
)
from .render import DirectionImage, TANGENT_FIELDS, render_directions
from .scene import Scene
from .surfaces import resolve_surface_params, surface_spec
from brdfdiff.errors import InvalidInput

__all__ = ["Recipe", "DirectionTable", "build_table", "MAX_PIXELS"]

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


def table_statistics(image: DirectionImage):
    """coverage_4d, dark_fraction, the onion and theta_h/theta_d histograms, and the isotropic
    domain's histogram and coverage_iso, over the lit pixels of ``image``.

    The onion and theta_h/theta_d counts use the per-pixel bins from the renderer when present
    (binned by :func:`brdfdiff.precompute.coverage.onion_index`, the one rule, which the
    array path of :mod:`brdfdiff.precompute.coverage`, used otherwise, applies too); the
    isotropic cells are always binned from the stored float32 angles, so a reader recomputing
    them gets the same histogram.

    Returns
    -------
    tuple
        ``(coverage_4d, dark_fraction, onion_histogram, half_diff_histogram, iso_histogram,
        coverage_iso)``.
    """
    lit = image.mask == 1
    iso = lit_iso_histogram(image.theta_i, image.phi_i, image.theta_v, image.phi_v, image.mask)
    cov_iso = float(np.count_nonzero(iso)) / N_ISO_CELLS
    if image.onion_bin is not None and image.hd_bin is not None:
        onion = np.bincount(image.onion_bin[lit], minlength=N_NODES**4).reshape((N_NODES,) * 4)
        hd = np.bincount(image.hd_bin[lit], minlength=90 * 90).reshape(90, 90)
        cov = float(np.count_nonzero(onion)) / N_NODES**4
        return cov, dark_fraction(image.mask), onion, hd, iso, cov_iso
    args = (image.theta_i[lit], image.phi_i[lit], image.theta_v[lit], image.phi_v[lit])
    args = tuple(a.astype(np.float64) for a in args)
    return (
        coverage_4d(*args),
        dark_fraction(image.mask),
        onion_histogram(*args),
        half_diff_histogram(*args),
        iso,
        cov_iso,
    )


def build_table(recipe: Recipe, grid: int = 256) -> DirectionTable:
    """Render the recipe and measure its coverage.

    Raises
    ------
    ValueError
        When the recipe is invalid (the message names the field).
    """
    recipe.validate()
    spec = surface_spec(recipe.surface)
    resolved, packed = resolve_surface_params(recipe.surface, recipe.surface_params)
    camera = recipe.scene.camera(recipe.fov_deg)
    light = recipe.scene.light()
    image = render_directions(
        spec.kind, packed, camera, light, recipe.width, recipe.height, recipe.tangent_field, grid
    )
    cov, dark, onion, hd, iso, cov_iso = table_statistics(image)
    return DirectionTable(
        recipe=recipe,
        image=image,
        surface_params=resolved,
        camera=camera.to_json(),
        light=light.to_json(),
        coverage_4d=cov,
        dark_fraction=dark,
        onion_histogram=onion,
        half_diff_histogram=hd,
        iso_histogram=iso,
        coverage_iso=cov_iso,
    )
