"""Where a search writes its recipe, its table and its log (``brdfdiff tables optimize``)."""

from __future__ import annotations

import os
from pathlib import Path

from brdfdiff.infra.files import output_directory
from brdfdiff.infra.userdirs import tables_dir
from brdfdiff.precompute.recipes import user_recipes_dir

__all__ = ["output_dirs"]


def output_dirs(out: str | os.PathLike | None) -> tuple[Path, Path, Path]:
    """(recipe, table, log) directories of a search, created and checked writable.

    ``out`` given: all three are ``out``.  Otherwise the user's recipe directory
    (:func:`brdfdiff.precompute.recipes.user_recipes_dir`), the table directory and its
    ``optimize-logs/``; never the installed package.

    Raises
    ------
    ValueError
        A directory cannot be created or is not writable (named).
    """
    if out:
        dirs = (Path(out),) * 3
    else:
        dirs = (user_recipes_dir(), tables_dir(), tables_dir() / "optimize-logs")
    for d in dirs:
        output_directory(d)
    return dirs

