"""The pytest plugin of brdfdiff (entry point ``pytest11``: ``brdfdiff``), loaded by pytest
wherever brdfdiff is installed.

Options
-------
``--brdfdiff-maps DIR``
    Keep the difference maps and both renders (EXR + PNG) and the blind-spot picture of every
    failing :func:`brdfdiff.testing.assert_brdf_close` called without ``maps_dir``, as
    ``DIR/<test>/<surface>-<map>.{png,exr}`` and ``DIR/<test>/<surface>-blindspot.png``
    (``<test>``: :func:`brdfdiff.testing.maps_folder_name`; unique in the run, ``-2``, ``-3``
    for a test's later failing calls; each path at most 60 characters below ``DIR``).  A
    relative ``DIR`` is taken from the directory pytest was started in.
``--brdfdiff-tables DIR``
    The table directory of the ``brdfdiff_tables`` fixture (default ``$BRDFDIFF_TABLES``,
    else the user cache).

Fixtures
--------
``brdfdiff_tables`` (session scope)
    One :class:`brdfdiff.table_store.TableStore` for the whole run; pass it as ``store=`` to
    :func:`~brdfdiff.testing.assert_brdf_close` and every table is read or built once per run::

        def test_codec(brdfdiff_tables):
            assert_brdf_close(ref, decoded, store=brdfdiff_tables, resolution=(160, 120))

Loading the plugin imports nothing of brdfdiff's engine (nor numba) and changes nothing in the
process: no environment variable, no numba setting.  The only state it sets, the maps
directory of :mod:`brdfdiff.testing` and the id of the running test, is set only when
``--brdfdiff-maps`` is given (or :mod:`brdfdiff.testing` is already imported, as in a
pytest run inside another, ``pytester``) and is restored when the run ends.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

_PREVIOUS = pytest.StashKey[tuple]()


def pytest_addoption(parser) -> None:
    group = parser.getgroup("brdfdiff", "brdfdiff BRDF assertions (brdfdiff.testing)")
    group.addoption("--brdfdiff-maps", metavar="DIR", default=None, dest="brdfdiff_maps",
                    help="keep the difference maps (EXR + PNG), both renders and the "
                         "blind-spot picture of failing assert_brdf_close calls: "
                         "DIR/<test>/<surface>-<map>.png, e.g. "
                         "DIR/test_codec.test_fit-q8/surface2-delta_e2000.png and "
                         "surface2-blindspot.png; <test> is the test id without directory "
                         "and .py ('::' -> '.', '[id]' -> '-id'), shortened with a 6-digit "
                         "hash when needed, '-2', '-3' for a test's later failing calls; "
                         "every path at most 60 characters below DIR")
    group.addoption("--brdfdiff-tables", metavar="DIR", default=None, dest="brdfdiff_tables",
                    help="table directory of the brdfdiff_tables fixture (default "
                         "$BRDFDIFF_TABLES or the user cache)")


def _path(config, value: str) -> Path:
    p = Path(value).expanduser()
    return p if p.is_absolute() else Path(config.invocation_params.dir) / p


def pytest_configure(config) -> None:
    value = config.getoption("brdfdiff_maps", None)
    if value is None and "brdfdiff.testing" not in sys.modules:
        return  # nothing to set, and nobody set anything (an enclosing run, pytester)
    from brdfdiff import testing  # light: the engine is imported on the first assertion

    state = testing._PLUGIN
    config.stash[_PREVIOUS] = state.save()
    state.start(_path(config, value) if value is not None else None)  # this run's own setting

    def restore() -> None:
        state.load(config.stash[_PREVIOUS])

    config.add_cleanup(restore)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    if item.config.getoption("brdfdiff_maps", None) is None:
        yield
        return
    from brdfdiff import testing  # deferred: pytest loads this plugin in every run

    state = testing._PLUGIN
    before = state.test_id
    state.test_id = item.nodeid
    try:
        yield
    finally:
        state.test_id = before


@pytest.fixture(scope="session")
def brdfdiff_tables(pytestconfig):
    """One :class:`~brdfdiff.table_store.TableStore` for the whole test run (``--brdfdiff-tables
    DIR``, else ``$BRDFDIFF_TABLES`` or the user cache): tables are read or built once."""
    from brdfdiff.table_store import TableStore  # deferred: pytest loads this plugin in every run

    value = pytestconfig.getoption("brdfdiff_tables", None)
    return TableStore(_path(pytestconfig, value) if value else None)
