"""One evaluation of a search: a :class:`Task` (picklable, self-contained) and
:func:`evaluate`, which renders the candidate and scores it.

Both searches (:mod:`~brdfdiff.precompute.optimize.single_view`,
:mod:`~brdfdiff.precompute.optimize.stack`) send their tasks through an executor of
:mod:`brdfdiff.infra.executors`.  :func:`evaluate` is pure, so a task rerun after a lost worker
gives the same result, and every random number is drawn in the parent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.scene import Scene
from brdfdiff.tables.direction_table import Recipe

from .objectives import ISO_OBJECTIVES, OBJECTIVES
from .space import param_space

__all__ = ["Task", "evaluate"]


@dataclass(frozen=True)
class Task:
    """One evaluation: picklable, self-contained."""

    family: str
    surface_params: dict
    scene: dict
    width: int
    height: int
    objective: str = "coverage"
    grid: int = 128
    fov_deg: float = 50.0
    want_bins: bool = False
    tangent_field: str = "radial"


def evaluate(task: Task) -> dict:
    """Render one candidate at the task size and score it.

    Returns
    -------
    dict
        ``score`` (the task's objective), ``coverage`` (coverage_4d), ``coverage_iso`` and
        ``dark`` (dark fraction), all fractions in [0, 1]; with ``want_bins`` also ``bins``
        (int32 flat indices of the occupied cells of the objective's domain) and ``theta_d``
        (``[lowest, highest]`` 1-degree theta_d bin of the lit pixels, or None).

    Raises
    ------
    ValueError
        Before rendering, when any searched parameter lies outside its range.
    """
    space = param_space(task.family)
    space.check(task.surface_params, task.scene)
    recipe = Recipe("candidate", task.family, dict(task.surface_params), Scene(**task.scene),
                    task.width, task.height, tangent_field=task.tangent_field,
                    fov_deg=task.fov_deg)
    table = build_table(recipe, grid=task.grid)
    hist = table.iso_histogram if task.objective in ISO_OBJECTIVES else table.onion_histogram
    out = {
        "score": OBJECTIVES[task.objective](hist),
        "coverage": table.coverage_4d,
        "coverage_iso": table.coverage_iso,
        "dark": table.dark_fraction,
    }
    if task.want_bins:
        img = table.image
        lit = img.mask == 1
        if task.objective in ISO_OBJECTIVES:  # flat cells of the isotropic domain
            out["bins"] = np.flatnonzero(table.iso_histogram).astype(np.int32)
        else:
            out["bins"] = np.unique(img.onion_bin[lit]).astype(np.int32)
        d = img.hd_bin[lit] % 90  # 1-degree theta_d bins (hd_bin = 90 theta_h + theta_d)
        out["theta_d"] = [int(d.min()), int(d.max())] if d.size else None
    return out
