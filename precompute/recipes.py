"""The shipped table recipes (``tables/recipes/*.json``, package data) and where built
tables live (:func:`~brdfdiff.infra.userdirs.tables_dir`)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.userdirs import tables_dir
from brdfdiff.tables.direction_table import Recipe

__all__ = [
    "recipes_dir",
    "user_recipes_dir",
    "load_recipe",
    "shipped_recipes",
    "SHIPPED",
    "StackRecipe",
    "load_stack_recipe",
    "shipped_stacks",
]

#: Names of the five shipped tables, in the order of the paper.
SHIPPED = ("sphere", "blob", "surface1", "surface2", "surface3")


def recipes_dir() -> Path:
    """Directory of the shipped recipe JSON files: package data of ``brdfdiff.tables``
    (``tables/recipes`` of the repository)."""
    return Path(str(resources.files("brdfdiff.tables"))) / "recipes"


def load_recipe(path: str | os.PathLike) -> Recipe:
    """Read one recipe JSON file; ``ValueError`` naming the file on any problem."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise InvalidInput(f"{p}: no such recipe") from None
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"{p}: invalid JSON ({exc.msg} at line {exc.lineno})") from None
    try:
        recipe = Recipe.from_json(data)
        recipe.validate()
    except ValueError as exc:
        raise InvalidInput(f"{p}: {exc}") from None
    return recipe


def user_recipes_dir() -> Path:
    """Directory of the user's own recipes: ``tables_dir()/recipes``.

    ``brdfdiff tables optimize`` writes its recipes there (never into the installed package),
    and they are listed after the shipped ones.
    """
    return tables_dir() / "recipes"


def _recipe_files(sub: str = "") -> list[Path]:
    files = sorted((recipes_dir() / sub).glob("*.json"))
    shipped = {p.name for p in files}
    user = user_recipes_dir() / sub
    if user.is_dir():
        files += [p for p in sorted(user.glob("*.json")) if p.name not in shipped]
    return files


def shipped_recipes() -> dict[str, Recipe]:
    """Every recipe, by name: the shipped ones (:func:`recipes_dir`; the five of the paper
    first), then the user's (:func:`user_recipes_dir`)."""
    found = {}
    for path in _recipe_files():
        recipe = load_recipe(path)
        found.setdefault(recipe.name, recipe)
    ordered = {n: found[n] for n in SHIPPED if n in found}
    ordered.update({n: r for n, r in found.items() if n not in ordered})
    return ordered


@dataclass(frozen=True)
class StackRecipe:
    """A view stack (``tables/FORMAT.md``, "Stacked tables"): K recipes of one surface family
    (each view has its own scene and may have its own surface parameters)."""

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
            raise InvalidInput(f"stack {self.name}: no views")
        for v in self.views:
            v.validate()
            if v.surface != self.surface:
                raise InvalidInput(f"stack {self.name}: every view must show the same surface "
                                 f"family ({self.surface}), view {v.name} shows {v.surface}")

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
        raise InvalidInput(f"{p}: no such stack recipe") from None
    except (KeyError, TypeError, json.JSONDecodeError, ValueError) as exc:
        raise InvalidInput(f"{p}: invalid stack recipe ({exc})") from None
    return stack


def shipped_stacks() -> dict[str, StackRecipe]:
    """Every stack recipe in ``tables/recipes/stacks/`` (then the user's
    ``user_recipes_dir()/stacks``), by name."""
    found = {}
    for path in _recipe_files("stacks"):
        stack = load_stack_recipe(path)
        found.setdefault(stack.name, stack)
    return found
