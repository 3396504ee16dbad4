"""The search space of a single-view search (HFM16 Section 4): which parameters are searched,
their ranges, and the moves between points.

The search space of a family is the four surface parameters of the paper (s, R, nr, na; for
surface2/3 the ranges of :data:`brdfdiff.precompute.surfaces.SURFACES`) plus the six scene
parameters (:data:`brdfdiff.precompute.scene.SCENE_RANGES`); sphere and blob have only the six
scene parameters.
``na`` is integer-valued (rounded) so that the surface stays continuous at phi = 0.  Option
flags (surface2 ``hs_scaled``, surface3 ``m2_threshold``) and the sphere/blob radius are held at
the values of the family's shipped baseline recipe.

Internally a state is a vector ``u`` in the unit cube; :meth:`ParamSpace.values` maps it to
parameter values that are always inside their ranges (reflection at the bounds, wrap-around for
the azimuths, rounding for integer dimensions).  :meth:`ParamSpace.check` re-checks every value
and raises ``ValueError`` (:class:`~brdfdiff.errors.InvalidInput`) naming the first one out of
range.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.precompute.recipes import load_recipe, recipes_dir
from brdfdiff.precompute.scene import SCENE_RANGES, Scene
from brdfdiff.precompute.surfaces import resolve_surface_params, surface_spec
from brdfdiff.tables.direction_table import Recipe

__all__ = [
    "Dim",
    "ParamSpace",
    "param_space",
    "baseline_recipe",
    "FIXED_SURFACE_PARAMS",
    "INTEGER_PARAMS",
    "PERIODIC_PARAMS",
    "DIGITS",
]

#: Surface parameters that are option flags or fixed sizes, not searched.
FIXED_SURFACE_PARAMS = {"hs_scaled", "m2_threshold", "rho"}
#: Integer-valued parameters (continuity of the surface at phi = 0).
INTEGER_PARAMS = {"na", "m"}
#: Periodic scene parameters (degrees).
PERIODIC_PARAMS = {"phi_v", "phi_i"}
#: Digits kept in every evaluated value (so a recipe reproduces the evaluation exactly).
DIGITS = 5


@dataclass(frozen=True)
class Dim:
    """One searched parameter: closed range, group (surface or scene) and its kind."""

    name: str
    low: float
    high: float
    group: str
    integer: bool = False
    periodic: bool = False

    def value(self, u: float) -> float:
        """Value for the unit coordinate ``u`` (always inside [low, high])."""
        u = min(max(float(u), 0.0), 1.0)
        v = self.low + u * (self.high - self.low)
        if self.integer:
            v = float(min(max(round(v), math.ceil(self.low)), math.floor(self.high)))
        else:
            v = min(max(round(v, DIGITS), self.low), self.high)
        return v

    def unit(self, v: float) -> float:
        return (float(v) - self.low) / (self.high - self.low)


@dataclass(frozen=True)
class ParamSpace:
    """The searched dimensions of a family plus its fixed surface parameters."""

    family: str
    dims: tuple[Dim, ...]
    fixed: dict

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dims)

    def values(self, u: Sequence[float]) -> tuple[dict, dict]:
        """(surface_params, scene dict) for the unit vector ``u``."""
        surface = dict(self.fixed)
        scene = {}
        for d, x in zip(self.dims, u, strict=True):
            (surface if d.group == "surface" else scene)[d.name] = d.value(x)
        return surface, scene

    def unit(self, surface: dict, scene: dict) -> np.ndarray:
        return np.array(
            [d.unit((surface if d.group == "surface" else scene)[d.name]) for d in self.dims]
        )

    def check(self, surface: dict, scene: dict) -> None:
        """Raise ``ValueError`` naming the first searched value outside its range."""
        for d in self.dims:
            v = (surface if d.group == "surface" else scene).get(d.name)
            if v is None or not math.isfinite(v) or not (d.low <= v <= d.high):
                raise InvalidInput(
                    f"{self.family}: parameter {d.name}={v} outside [{d.low:g}, {d.high:g}]"
                )
            if d.integer and v != round(v):
                raise InvalidInput(f"{self.family}: parameter {d.name}={v} must be an integer")
        resolve_surface_params(self.family, surface)
        Scene(**scene).validate()

    def random_unit(self, rng: np.random.Generator) -> np.ndarray:
        return rng.random(len(self.dims))

    def propose(self, rng: np.random.Generator, u: np.ndarray, sigma: float) -> np.ndarray:
        """Gaussian step on a random subset of the dimensions, reflected (or wrapped) into [0, 1].

        Always draws the same number of random values, whatever the outcome.
        """
        n = len(self.dims)
        pick = rng.random(n) < max(1.0 / n, 0.3)
        pick[rng.integers(n)] = True
        step = rng.normal(0.0, sigma, n)
        out = np.array(u, dtype=np.float64)
        out[pick] += step[pick]
        for k, d in enumerate(self.dims):
            if d.periodic:
                out[k] = out[k] % 1.0
            else:
                x = out[k] % 2.0
                out[k] = 2.0 - x if x > 1.0 else x
        return out


def baseline_recipe(family: str) -> Recipe | None:
    """The shipped paper/baseline recipe of ``family`` (None when absent)."""
    path = recipes_dir() / f"{family}.json"
    return load_recipe(path) if path.is_file() else None


@functools.cache
def param_space(family: str) -> ParamSpace:
    """Searched dimensions of ``family``: 4 surface + 6 scene (sphere, blob: 6 scene)."""
    spec = surface_spec(family)
    base = baseline_recipe(family)
    base_params = dict(base.surface_params) if base else {}
    dims = []
    fixed = {}
    for p in spec.params:
        if p.name in FIXED_SURFACE_PARAMS:
            fixed[p.name] = float(base_params.get(p.name, p.default))
            continue
        dims.append(Dim(p.name, p.low, p.high, "surface", integer=p.name in INTEGER_PARAMS))
    for name, (lo, hi) in SCENE_RANGES.items():
        dims.append(Dim(name, lo, hi, "scene", periodic=name in PERIODIC_PARAMS))
    return ParamSpace(family, tuple(dims), fixed)

