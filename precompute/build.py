"""From a recipe (surface, parameters, scene) to a direction table in memory.  No I/O."""

from __future__ import annotations

import numpy as np

from brdfdiff.tables.direction_table import DirectionTable, Recipe

from .coverage import (
    N_ISO_CELLS,
    N_NODES,
    coverage_4d,
    dark_fraction,
    half_diff_histogram,
    lit_iso_histogram,
    onion_histogram,
)
from .render import DirectionImage, render_directions
from .surfaces import resolve_surface_params, surface_spec

__all__ = ["build_table", "table_statistics"]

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
