"""Shared fixtures: small direction tables built once per session."""

from __future__ import annotations

import pytest

from brdfdiff.precompute.build import Recipe, build_table
from brdfdiff.precompute.recipes import shipped_recipes

SMALL = (160, 120)


@pytest.fixture(scope="session")
def recipes() -> dict[str, Recipe]:
    return shipped_recipes()


@pytest.fixture(scope="session")
def small_tables(recipes):
    """The six families' shipped recipes built at 160 x 120, in memory."""
    return {n: build_table(recipes[n].with_size(*SMALL)) for n in
            ("sphere", "blob", "surface1", "surface2", "surface3", "waves")}
