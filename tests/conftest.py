"""Shared fixtures: small direction tables built once per session."""

from __future__ import annotations

import os

import pytest

from brdfdiff.infra.userdirs import numba_cache_dir

# The test session is a library caller that chooses where numba caches, before any kernel is
# defined: the directory the brdfdiff command uses, so the kernels compiled here serve the
# command's subprocesses too (importing brdfdiff no longer sets it; tests/service/
# test_polite_library.py checks that).
os.environ.setdefault("NUMBA_CACHE_DIR", str(numba_cache_dir()))

from brdfdiff.precompute.build import build_table  # noqa: E402
from brdfdiff.precompute.recipes import shipped_recipes
from brdfdiff.tables.direction_table import Recipe  # noqa: E402

SMALL = (160, 120)
#: Anisotropic GGX (alpha_x 0.08, alpha_y 0.3) over a coloured Lambert base: the reference
#: material of the gate's and the scale-out tests' UTIA files.
ANISO = {"lobes": [
    {"model": "lambert", "params": {"albedo": [0.3, 0.2, 0.1]}},
    {"model": "ggx", "params": {"alpha_x": 0.08, "alpha_y": 0.3, "f0": 0.9}},
]}


@pytest.fixture(scope="session")
def aniso_utia(tmp_path_factory):
    """``aniso.bin``: ``ANISO`` tabulated in the UTIA layout (a real .bin file), written once
    a session; a test that wants it beside other files copies it."""
    from brdfdiff.brdf import load_brdf, write_utia

    path = tmp_path_factory.mktemp("aniso_utia") / "aniso.bin"
    write_utia(path, load_brdf(ANISO))
    return path


@pytest.fixture(scope="session")
def recipes() -> dict[str, Recipe]:
    return shipped_recipes()


@pytest.fixture(scope="session")
def small_tables(recipes):
    """The six families' shipped recipes built at 160 x 120, in memory."""
    return {n: build_table(recipes[n].with_size(*SMALL)) for n in
            ("sphere", "blob", "surface1", "surface2", "surface3", "waves")}
