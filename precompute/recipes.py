"""The shipped table recipes (``tables/recipes/*.json``) and where built tables live."""

from __future__ import annotations

import json
import os
from pathlib import Path

from .build import Recipe

__all__ = ["tables_dir", "recipes_dir", "load_recipe", "shipped_recipes", "SHIPPED"]

#: Names of the five shipped tables, in the order of the paper.
SHIPPED = ("sphere", "blob", "surface1", "surface2", "surface3")


def tables_dir() -> Path:
    """Directory of built tables: ``$BRDFDIFF_TABLES`` or the repository's ``tables/``."""
    env = os.environ.get("BRDFDIFF_TABLES")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1] / "tables"


def recipes_dir() -> Path:
    """Directory of the recipe JSON files (``tables/recipes`` of the repository)."""
    return Path(__file__).resolve().parents[1] / "tables" / "recipes"


def load_recipe(path: str | os.PathLike) -> Recipe:
    """Read one recipe JSON file; ``ValueError`` naming the file on any problem."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise ValueError(f"{p}: no such recipe") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: invalid JSON ({exc.msg} at line {exc.lineno})") from None
    try:
        recipe = Recipe.from_json(data)
        recipe.validate()
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
    return recipe


def shipped_recipes() -> dict[str, Recipe]:
    """Every recipe in :func:`recipes_dir`, by name (shipped ones first, then the rest)."""
    found = {}
    for path in sorted(recipes_dir().glob("*.json")):
        recipe = load_recipe(path)
        found[recipe.name] = recipe
    ordered = {n: found[n] for n in SHIPPED if n in found}
    ordered.update({n: r for n, r in found.items() if n not in ordered})
    return ordered
