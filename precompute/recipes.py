"""The shipped table recipes (``tables/recipes/*.json``) and where built tables live."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from .build import Recipe

__all__ = [
    "tables_dir",
    "recipes_dir",
    "load_recipe",
    "shipped_recipes",
    "SHIPPED",
    "StackRecipe",
    "load_stack_recipe",
    "shipped_stacks",
]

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


@dataclass(frozen=True)
class StackRecipe:
    """A view stack (``tables/FORMAT.md``, "Stacked tables"): K recipes of one surface."""

    name: str
    description: str
    views: tuple[Recipe, ...]

    @property
    def width(self) -> int:
        return self.views[0].width

    @property
    def height(self) -> int:
        return self.views[0].height

    @property
    def surface(self) -> str:
        return self.views[0].surface

    def with_size(self, width: int, height: int) -> StackRecipe:
        return StackRecipe(self.name, self.description,
                           tuple(v.with_size(width, height) for v in self.views))

    def validate(self) -> None:
        if not self.views:
            raise ValueError(f"stack {self.name}: no views")
        for v in self.views:
            v.validate()
            if v.surface != self.surface or v.surface_params != self.views[0].surface_params:
                raise ValueError(f"stack {self.name}: every view must show the same surface")

    def to_json(self) -> dict:
        return {"name": self.name, "description": self.description,
                "views": [v.to_json() for v in self.views]}


def load_stack_recipe(path: str | os.PathLike) -> StackRecipe:
    """Read a stack recipe (``{"name", "description", "views": [recipe, ...]}``)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
        stack = StackRecipe(str(data["name"]), str(data.get("description", "")),
                            tuple(Recipe.from_json(v) for v in data["views"]))
        stack.validate()
    except FileNotFoundError:
        raise ValueError(f"{p}: no such stack recipe") from None
    except (KeyError, TypeError, json.JSONDecodeError, ValueError) as exc:
        raise ValueError(f"{p}: invalid stack recipe ({exc})") from None
    return stack


def shipped_stacks() -> dict[str, StackRecipe]:
    """Every stack recipe in ``tables/recipes/stacks/``, by name."""
    found = {}
    for path in sorted((recipes_dir() / "stacks").glob("*.json")):
        stack = load_stack_recipe(path)
        found[stack.name] = stack
    return found
