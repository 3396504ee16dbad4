"""Fixtures of the HTTP tests: small (160x120) prebuilt tables and an app on them."""

from __future__ import annotations

import pytest
from _http_support import GGX_B, SMALL, make_client


@pytest.fixture(scope="session")
def http_tables(tmp_path_factory):
    """A table directory with every shipped table prebuilt at 160x120."""
    from brdfdiff.table_store import TableStore

    directory = tmp_path_factory.mktemp("http-tables")
    store = TableStore(directory)
    for name in store.names():
        store.get(name, SMALL)
    return directory


@pytest.fixture(scope="session")
def http_settings(http_tables):
    from brdfdiff.http import Settings

    return Settings(tables=http_tables, default_resolution=SMALL, workers=2)


@pytest.fixture(scope="session")
def client(http_settings):
    with make_client(http_settings) as c:
        yield c


@pytest.fixture(scope="session")
def grid_file(tmp_path_factory):
    """A small brdfdiff HDF5 grid file (a tabulated GGX) as bytes."""
    from brdfdiff.brdf import parse_material, write_grid
    from brdfdiff.brdf.measured.grid import default_phi_axis, default_theta_axis

    path = tmp_path_factory.mktemp("grid") / "ggx.h5"
    t, p = default_theta_axis(6), default_phi_axis(12)
    write_grid(path, parse_material(GGX_B), t, p, t, p)
    return path.read_bytes()
