"""The one naming rule for table files, and whether a file found under a name may serve.

A direction table or view stack built from the recipe ``NAME`` at ``W`` x ``H`` pixels is the
file ``NAME@WxH.h5`` in a table directory, whatever wrote it (``brdfdiff tables build``, the
table store of ``compare``/``check``/``serve``, ``brdfdiff warmup``, ``api.build_table``,
``tables optimize``).  The size is always in the name, so two sizes never share a file and
no command overwrites a table of another size.

A file found under its name serves a request only when it holds that size, was written by
this renderer version and was built from the same recipe (:func:`recipe_digest`).
:func:`mismatch` says why not; the table store then reports the file and either rebuilds it
(saying so) or refuses.  ``tables/FORMAT.md`` states the rule.
"""

from __future__ import annotations

import hashlib
import json
import re

__all__ = ["table_file_name", "parse_table_file_name", "recipe_digest", "file_recipe_digest",
           "mismatch", "TABLE_FILE_PATTERN"]

#: What :func:`table_file_name` produces: ``NAME@WxH.h5``.
TABLE_FILE_PATTERN = re.compile(r"^(?P<name>.+)@(?P<w>[1-9][0-9]*)x(?P<h>[1-9][0-9]*)\.h5$")


def table_file_name(name: str, width: int, height: int) -> str:
    """The file name of the table or stack ``name`` at ``width`` x ``height`` pixels.

    >>> table_file_name("surface2", 640, 480)
    'surface2@640x480.h5'
    """
    return f"{name}@{int(width)}x{int(height)}.h5"


def parse_table_file_name(filename: str) -> tuple[str, int, int] | None:
    """``(name, width, height)`` of a file name made by :func:`table_file_name`, else None."""
    m = TABLE_FILE_PATTERN.match(filename)
    if m is None:
        return None
    return m["name"], int(m["w"]), int(m["h"])


def _canonical(recipe_json: dict) -> dict:
    # the description is prose: it does not change a pixel
    return {k: v for k, v in recipe_json.items() if k != "description"}


def recipe_digest(recipe) -> str:
    """SHA-256 (hex) of what a table is built from: the recipe's JSON without its
    description, canonically serialised; for a stack, of its views' recipes in order.

    Parameters
    ----------
    recipe : Recipe, StackRecipe, dict or list of dict
        A recipe object (anything with ``to_json()``; a stack has ``views``), a recipe's JSON
        dict, or the list of a stack's view recipe dicts.
    """
    views = getattr(recipe, "views", None)
    if views is not None:
        recipe = [v.to_json() for v in views]
    elif hasattr(recipe, "to_json"):
        recipe = recipe.to_json()
    if isinstance(recipe, dict):
        payload = _canonical(recipe)
    else:
        payload = {"views": [_canonical(v) for v in recipe]}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def file_recipe_digest(table) -> str:
    """:func:`recipe_digest` of the recipe(s) recorded in a read table or stack (its
    ``recipe`` attribute; a stack's views' ``recipe`` attributes)."""
    views = getattr(table, "views", None)
    if views is not None:
        return recipe_digest([v.attrs["recipe"] for v in views])
    return recipe_digest(table.attrs["recipe"])


def mismatch(table, recipe, renderer_version: int | None) -> list[str]:
    """Why the read ``table`` cannot serve ``recipe`` (at the recipe's size); empty if it can.

    Parameters
    ----------
    table : LoadedTable or StackTable
        As read from disk.
    recipe : Recipe or StackRecipe
        What is asked for (its ``width`` and ``height`` are the size asked for).
    renderer_version : int or None
        The version this brdfdiff's ray caster writes; None accepts any (a store that may not
        build has nothing better than the file it has).

    Returns
    -------
    list of str
        Reasons, in words: another size, another renderer version, another recipe.
    """
    reasons = []
    if (table.width, table.height) != (recipe.width, recipe.height):
        reasons.append(f"it holds {table.width}x{table.height}, not "
                       f"{recipe.width}x{recipe.height}")
    views = getattr(table, "views", [table])
    found = {int(v.attrs.get("renderer_version", 1)) for v in views}
    if renderer_version is not None and found != {renderer_version}:
        reasons.append(f"it was written by renderer version "
                       f"{', '.join(map(str, sorted(found)))}, this brdfdiff writes "
                       f"{renderer_version}")
    try:
        digest = file_recipe_digest(table)
    except (KeyError, TypeError, AttributeError):
        digest = None
    expected = recipe_digest(recipe.with_size(table.width, table.height))
    if digest is None:
        reasons.append("it records no recipe")
    elif digest != expected:
        reasons.append(f"it was built from another recipe (digest {digest[:12]}, "
                       f"expected {expected[:12]})")
    return reasons
