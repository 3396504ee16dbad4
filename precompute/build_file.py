"""Build a table recipe or a stack recipe into its file (:func:`build_to_file`)."""

from __future__ import annotations

import os

import numpy as np

from brdfdiff.errors import raise_if_stopped
from brdfdiff.tables.schema import write_table
from brdfdiff.tables.stackfile import stack_coverage, write_stack

from .build import build_table

__all__ = ["build_to_file"]


def build_to_file(recipe, path: str | os.PathLike, stop=None) -> dict:
    """Build a table recipe or a stack recipe and write it to ``path`` (atomically).

    Parameters
    ----------
    recipe : Recipe or StackRecipe
        A single table (:class:`~brdfdiff.tables.direction_table.Recipe`) or a view stack
        (:class:`~brdfdiff.precompute.recipes.StackRecipe`, anything with ``views``).
    path : path-like
        The ``.h5`` file to write (:func:`brdfdiff.tables.naming.table_file_name`
        names it in a table directory).
    stop : threading.Event, optional
        Checked before each view of a stack: once set, :class:`BuildStopped` is raised and
        nothing is written.

    Returns
    -------
    dict
        ``{"path", "views", "coverage_4d", "dark_fraction"}``: for a stack the union coverage
        and the mean dark fraction over the views.
    """
    views = getattr(recipe, "views", None)
    if views is None:
        table = build_table(recipe)
        final = write_table(path, table)
        return {"path": final, "views": 1, "coverage_4d": float(table.coverage_4d),
                "dark_fraction": float(table.dark_fraction)}
    tables = []
    for view in views:
        raise_if_stopped(stop, f"build of stack {recipe.name} stopped; nothing written")
        tables.append(build_table(view))
    final = write_stack(path, tables, extra_attrs={"stack_name": recipe.name,
                                                   "recipes": [v.to_json() for v in views]})
    return {"path": final, "views": len(tables), "coverage_4d": stack_coverage(tables),
            "dark_fraction": float(np.mean([t.dark_fraction for t in tables]))}
