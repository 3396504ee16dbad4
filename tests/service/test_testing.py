"""``brdfdiff.testing.assert_brdf_close`` and the pytest plugin (``--brdfdiff-maps``, the
``brdfdiff_tables`` fixture), the plugin run in pytest sessions of their own (``pytester``,
in-process).  Tables are 64 x 48, built once for the module."""

from __future__ import annotations

import json
import os
import sys
import warnings

import pytest
from PIL import Image

import brdfdiff
from brdfdiff import testing
from brdfdiff.brdf.models import GGX
from brdfdiff.errors import InvalidInput, NotFound
from brdfdiff.table_store import TableStore
from brdfdiff.testing import BrdfCloseWarning, assert_brdf_close

pytest_plugins = ["pytester"]

RES = (64, 48)
GGX_02 = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
GGX_04 = {"model": "ggx", "params": {"alpha_x": 0.4, "alpha_y": 0.4}}
#: The tests of the report's words and rules name the paper's surface (the default surface
#: of a pair is tests/service/test_surface_choice.py's).
PAPER = ["surface2"]


@pytest.fixture(scope="module")
def tables_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("testing-tables")


@pytest.fixture(scope="module")
def store(tables_dir):
    return TableStore(tables_dir)


@pytest.fixture(scope="module")
def rough_delta_e(store):
    """ΔE2000 of GGX alpha 0.2 against 0.4 on surface2 at 64 x 48, from brdfdiff.compare."""
    r = brdfdiff.compare(GGX_02, GGX_04, resolution=RES, tables=store, surfaces=PAPER)
    return r.surfaces["surface2"].metrics["delta_e2000"]


def _plugin_args(request) -> list[str]:
    """``-p`` for the plugin when pytest does not auto-load entry points here."""
    if request.config.pluginmanager.has_plugin("brdfdiff"):
        return []
    return ["-p", "brdfdiff.pytest_plugin"]


# ------------------------------------------------------------------------------ the function
def test_same_brdf_passes_and_returns_the_gate_report(store):
    report = assert_brdf_close(GGX(alpha_x=0.2, alpha_y=0.2), GGX_02, resolution=RES,
                               store=store, fail_above={"delta_e2000": 0.01}, surfaces=PAPER)
    (pair,) = report.pairs
    (surface,) = pair.surfaces
    assert report.status == "pass" and surface.surface == "surface2"
    assert surface.metrics["delta_e2000"] < 1e-6 and surface.metrics["visible_fraction"] == 1


def test_failure_names_surface_metric_value_limit_and_blind_spot(store, rough_delta_e):
    with pytest.raises(AssertionError) as info:
        assert_brdf_close(GGX_02, GGX(alpha_x=0.4, alpha_y=0.4), resolution=RES, store=store,
                          fail_above="delta_e2000=1.0", fail_below={"ssim": 0.5},
                          surfaces=PAPER)
    text = str(info.value)
    lines = text.splitlines()
    row = next(ln for ln in lines if "delta_e2000" in ln and "fail_above" in ln).split()
    assert row == ["surface2", "delta_e2000", f"{rough_delta_e:.4g}", "<=", "1", "fail_above",
                   "FAIL"]
    row = next(ln for ln in lines if "ssim" in ln).split()
    assert row[:2] == ["surface2", "ssim"] and row[3:] == [">=", "0.5", "fail_below", "ok"]
    assert ("ggx(alpha_x=0.2, alpha_y=0.2, f0=[0.04, 0.04, 0.04]) vs "
            "ggx(alpha_x=0.4, alpha_y=0.4, f0=[0.04, 0.04, 0.04])") in lines[0]
    assert "blind spot: surface2 sees" in text and "visible_fraction" in text


def test_without_rules_the_default_limit_applies(store, rough_delta_e):
    assert rough_delta_e > testing.DEFAULT_FAIL_ABOVE["delta_e2000"]
    with pytest.raises(AssertionError, match=r"delta_e2000 .*<= 1 .*fail_above"):
        assert_brdf_close(GGX_02, GGX_04, resolution=RES, store=store, surfaces=PAPER)
    # only a warning rule: the default failing rule still applies
    with pytest.raises(AssertionError, match="fail_above"):
        assert_brdf_close(GGX_02, GGX_04, resolution=RES, store=store,
                          warn_above={"delta_e2000": 0.5}, surfaces=PAPER)


def test_a_pass_with_a_gate_warning_warns(store):
    with pytest.warns(BrdfCloseWarning, match=r"delta_e2000 .*<= 0.5 .*warn_above +warn"):
        report = assert_brdf_close(GGX_02, GGX_04, resolution=RES, store=store,
                                   fail_above={"delta_e2000": 50}, warn_above="delta_e2000=0.5")
    assert report.status == "warn"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning: the same BRDF, visible_fraction 1
        assert_brdf_close(GGX_02, GGX_02, resolution=RES, store=store)


def test_files_specs_and_user_brdfs(store, tmp_path):
    spec = tmp_path / "ggx.json"
    spec.write_text(json.dumps(GGX_02))
    ggx = GGX(alpha_x=0.2, alpha_y=0.2)

    def user(theta_i, phi_i, theta_o, phi_o):  # a user BRDF: the same GGX
        return ggx.evaluate(theta_i, phi_i, theta_o, phi_o)

    assert_brdf_close(spec, user, resolution=RES, store=str(store.directory),
                      fail_above={"delta_e2000": 1e-3})
    assert_brdf_close(str(spec), json.dumps(GGX_02), resolution=RES, store=store,
                      fail_above={"delta_e2000": 1e-3})
    with pytest.raises(AssertionError, match=f"{spec} vs "):
        assert_brdf_close(spec, GGX_04, resolution=RES, store=store)


def test_explicit_maps_dir(store, tmp_path):
    out = tmp_path / "maps"
    assert_brdf_close(GGX_02, GGX_02, resolution=RES, store=store, maps_dir=out)
    assert not out.exists()  # a pass writes nothing
    with pytest.raises(AssertionError, match="maps: 13 file"):
        assert_brdf_close(GGX_02, GGX_04, resolution=RES, store=store, maps_dir=out,
                          name="rough", surfaces=["surface2"])
    names = sorted(p.name for p in out.iterdir())
    assert "001-rough-surface2_delta_e2000.png" in names
    assert "001-rough-surface2_ref.exr" in names and len(names) == 13
    with Image.open(out / "001-rough-surface2_blindspot.png") as im:  # the blind-spot picture
        im.load()
        assert im.format == "PNG" and im.width > 600


@pytest.mark.parametrize("kw, error, match", [
    ({"fail_above": {"delta_e": 1}}, InvalidInput, "unknown metric 'delta_e'"),
    ({"fail_above": "delta_e2000"}, InvalidInput, "fail_above: expected METRIC=VALUE"),
    ({"fail_below": {"ssim": "high"}}, TypeError, "fail_below.ssim: expected a number"),
    ({"fail_above": 1.0}, TypeError, "fail_above: expected a dict"),
    ({"pixel_fail_percent": 2}, InvalidInput, "needs pixel_fail"),
    ({"pixel_fail": -1}, InvalidInput, "pixel_fail: expected a finite number"),
    ({"surfaces": ["teapot"]}, NotFound, "surfaces: unknown surface 'teapot'"),
    ({"resolution": (0, 10)}, InvalidInput, "resolution: 0x10 outside"),
    ({"store": 3}, TypeError, "store: expected a TableStore"),
    # a key is one metric name: no second rule hidden in it
    ({"fail_above": {"ssim=0.5,delta_e2000": 3}}, InvalidInput, "unknown metric 'ssim=0.5,"),
    ({"fail_above": {"delta_e2000": 10**400}}, InvalidInput, "expected a finite number"),
    ({"region": "everywhere"}, InvalidInput, "^region: expected one of"),
])
def test_bad_input_is_an_error_not_a_failed_assertion(store, kw, error, match):
    kw = {"store": store, "resolution": RES, **kw}
    with pytest.raises(error, match=match):
        assert_brdf_close(GGX_02, GGX_04, **kw)


def test_brdfs_differing_in_colour_only_have_different_names(store):
    tinted = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2, "f0": [0.9, 0.6, 0.3]}}
    with pytest.raises(AssertionError) as err:
        assert_brdf_close(GGX_02, tinted, store=store, resolution=RES)
    ref, test = str(err.value).splitlines()[0].split(": ")[0].split(" vs ")
    assert ref != test and "0.9, 0.6, 0.3" in test


def test_input_errors_keep_their_type_and_field(store):
    with pytest.raises(InvalidInput) as err:
        assert_brdf_close(GGX_02, GGX_04, store=store, resolution=RES, region="everywhere")
    assert err.value.field == "region"


def test_an_environment_failure_is_not_bad_input(store, monkeypatch):
    # a full disk while comparing reaches the test as the OSError it is
    import errno

    from brdfdiff import engine

    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(engine, "compare", full_disk)
    with pytest.raises(OSError) as err:
        assert_brdf_close(GGX_02, GGX_04, store=store, resolution=RES)
    assert not isinstance(err.value, InvalidInput) and err.value.errno == errno.ENOSPC


def test_pixel_rules_are_the_gates(store):
    with pytest.raises(AssertionError, match=r"pixel_hardfail +FAIL"):
        assert_brdf_close(GGX_02, GGX_04, resolution=RES, store=store, pixel_hardfail=5.0)
    assert_brdf_close(GGX_02, GGX_02, resolution=RES, store=store, pixel_fail=1.0,
                      pixel_fail_percent=0.0)


# -------------------------------------------------------------------------------- the plugin
INNER = """
from brdfdiff.brdf.models import GGX
from brdfdiff.testing import assert_brdf_close

RES = (64, 48)
STORES = []


def test_same(brdfdiff_tables):
    STORES.append(brdfdiff_tables)
    assert_brdf_close(GGX(alpha_x=0.2, alpha_y=0.2), GGX(alpha_x=0.2, alpha_y=0.2),
                      resolution=RES, store=brdfdiff_tables)


def test_rougher(brdfdiff_tables):
    STORES.append(brdfdiff_tables)
    assert_brdf_close(GGX(alpha_x=0.2, alpha_y=0.2), GGX(alpha_x=0.4, alpha_y=0.4),
                      fail_above={"delta_e2000": 1.0}, resolution=RES, store=brdfdiff_tables,
                      surfaces=["surface2"])


def test_one_store_per_run(brdfdiff_tables):
    assert len(STORES) == 2 and all(s is brdfdiff_tables for s in STORES)
    assert str(brdfdiff_tables.directory) == TABLES
"""


def _inner(pytester, tables_dir):
    pytester.makepyfile(test_inner_brdf=INNER + f"\nTABLES = {str(tables_dir)!r}\n")


def test_plugin_is_registered_by_the_entry_point():
    from importlib.metadata import entry_points

    (ep,) = [e for e in entry_points(group="pytest11") if e.name == "brdfdiff"]
    assert ep.value == "brdfdiff.pytest_plugin"


def test_plugin_pass_and_fail(pytester, request, tables_dir, rough_delta_e, monkeypatch,
                              tmp_path):
    _inner(pytester, tables_dir)
    outer = tmp_path / "outer-maps"  # as if this run had --brdfdiff-maps: not the inner run's
    monkeypatch.setattr(testing._PLUGIN, "maps_root", outer)
    result = pytester.runpytest(*_plugin_args(request), "--brdfdiff-tables", str(tables_dir),
                                "-p", "no:cacheprovider")
    result.assert_outcomes(passed=2, failed=1)
    out = result.stdout.str()
    assert "test_inner_brdf.py::test_rougher" in out
    row = [ln for ln in result.stdout.lines if ln.startswith("E ") and ln.endswith("FAIL")]
    assert row and row[0].split()[1:] == ["surface2", "delta_e2000", f"{rough_delta_e:.4g}",
                                          "<=", "1", "fail_above", "FAIL"]
    assert "blind spot: surface2 sees" in out
    assert "maps:" not in out  # no --brdfdiff-maps: nothing kept
    assert not (pytester.path / "maps").exists() and not outer.exists()
    assert testing._PLUGIN.maps_root == outer  # restored


def test_plugin_keeps_the_maps_of_failing_assertions(pytester, request, tables_dir):
    _inner(pytester, tables_dir)
    before = (testing._PLUGIN.maps_root, testing._PLUGIN.test_id)
    result = pytester.runpytest(*_plugin_args(request), "--brdfdiff-tables", str(tables_dir),
                                "--brdfdiff-maps", "maps", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=2, failed=1)
    root = pytester.path / "maps"
    (sub,) = list(root.iterdir())  # only the failing test's directory
    assert sub.name == "test_inner_brdf.test_rougher"  # the node id, short
    (ref,) = sub.glob("*-ref.png")
    surface = ref.name.removesuffix("-ref.png")  # the surface of the failing test
    pngs = sorted(p.name for p in sub.glob("*.png"))
    assert pngs == sorted(f"{surface}-{m}.png" for m in
                          ("ref", "test", "delta_e2000", "ssim", "flip", "abs_diff", "blindspot"))
    assert sorted(p.name for p in sub.glob("*.exr")) == sorted(
        f"{surface}-{m}.exr" for m in ("ref", "test", "delta_e2000", "ssim", "flip", "abs_diff"))
    for name in pngs:
        with Image.open(sub / name) as im:
            im.load()  # decodes
            assert im.format == "PNG" and im.width >= RES[0] and im.height >= RES[1]
    with Image.open(ref) as im:
        assert im.size == RES  # the render itself
    assert f"maps: 13 file(s) in {sub}" in result.stdout.str()
    # the run's settings are restored when it ends
    assert (testing._PLUGIN.maps_root, testing._PLUGIN.test_id) == before


def test_plugin_changes_nothing_in_the_process(pytester, request, tables_dir):
    """Loading the plugin sets no environment variable and imports no engine (nor numba)."""
    pytester.makepyfile(test_inner_polite="""
def test_plugin_loaded(pytestconfig):
    assert pytestconfig.pluginmanager.has_plugin("brdfdiff")
""")
    def env():  # but pytest's own PYTEST_CURRENT_TEST
        return {k: v for k, v in os.environ.items() if k != "PYTEST_CURRENT_TEST"}

    before = env()
    result = pytester.runpytest(*_plugin_args(request), "-p", "no:cacheprovider",
                                "--brdfdiff-maps", "maps")
    result.assert_outcomes(passed=1)
    assert env() == before
    code = ("import os, sys; env = dict(os.environ); import pytest, brdfdiff.pytest_plugin; "
            "assert os.environ == env; bad = [m for m in sys.modules if m == 'numba' or "
            "m.startswith(('brdfdiff.engine', 'brdfdiff.gate', 'numpy'))]; print(bad)")
    r = pytester.run(sys.executable, "-c", code)
    assert r.ret == 0 and r.outlines[-1] == "[]", r.errlines


def test_tables_is_the_same_option_as_store(store):
    report = assert_brdf_close(GGX_02, GGX_02, tables=store, resolution=RES)
    assert report.exit_code == 0
    with pytest.raises(InvalidInput, match="give one of them"):
        assert_brdf_close(GGX_02, GGX_02, tables=store, store=store, resolution=RES)


# ------------------------------------------------------------------ reports that read first
def _failure_sections(lines: list[str]) -> dict[str, list[str]]:
    """pytest's failure sections: test name -> its lines, from the ``____ name ____`` header
    (index 0) to the next header or the summary."""
    import re

    header = re.compile(r"^_{3,} (\S.*?) _{3,}$")
    out: dict[str, list[str]] = {}
    current = None
    for line in lines:
        m = header.match(line)
        if m:
            current = m.group(1)
            out[current] = [line]
        elif current is not None:
            if line.startswith("=") and "short test summary" in line or \
                    line.startswith("=") and " failed" in line:
                current = None
            else:
                out[current].append(line)
    return out


FIRST = """
from brdfdiff.brdf.models import GGX
from brdfdiff.testing import assert_brdf_close


def test_rougher(brdfdiff_tables):
    assert_brdf_close(GGX(alpha_x=0.2, alpha_y=0.2), GGX(alpha_x=0.4, alpha_y=0.4),
                      surfaces=["surface2"], fail_above={"delta_e2000": 1.0},
                      resolution=(64, 48), store=brdfdiff_tables)
"""


def test_the_failure_table_comes_first_in_pytests_report(pytester, request, tables_dir, store):
    """brdfdiff's frames are hidden: the table is within the first 30 lines of the failure."""
    rough = brdfdiff.compare(GGX_02, GGX_04, surfaces=["surface2"], resolution=RES,
                             tables=store).surfaces["surface2"].metrics["delta_e2000"]
    pytester.makepyfile(test_inner_first=FIRST)
    result = pytester.runpytest(*_plugin_args(request), "--brdfdiff-tables", str(tables_dir),
                                "-p", "no:cacheprovider")
    result.assert_outcomes(failed=1)
    section = _failure_sections(result.stdout.lines)["test_rougher"]
    rows = [k for k, ln in enumerate(section) if ln.startswith("E ") and ln.endswith("FAIL")]
    assert rows, "\n".join(section)
    assert rows[0] < 30, "\n".join(section[:rows[0] + 1])
    assert section[rows[0]].split()[1:] == ["surface2", "delta_e2000", f"{rough:.4g}", "<=",
                                            "1", "fail_above", "FAIL"]
    text = "\n".join(section)
    assert "def assert_brdf_close" not in text and "brdfdiff/testing.py" not in text
    assert "service/testing.py" not in text
    # the test's own line is shown, with the call that failed
    assert any(ln.startswith(">") and "assert_brdf_close(" in ln for ln in section)
    # an input error is an error of the test: its traceback is unchanged below our frame
    pytester.makepyfile(test_inner_bad="""
from brdfdiff.testing import assert_brdf_close


def test_bad_region():
    assert_brdf_close({"model": "lambert"}, {"model": "lambert"}, region="everywhere")
""")
    result = pytester.runpytest(*_plugin_args(request), "-p", "no:cacheprovider",
                                "test_inner_bad.py")
    result.assert_outcomes(failed=1)
    assert "region: expected one of" in result.stdout.str()


MANY = """
import pytest
from brdfdiff.brdf.models import GGX
from brdfdiff.testing import assert_brdf_close

RES = (64, 48)
A = GGX(alpha_x=0.2, alpha_y=0.2)


def far(store, surfaces=("surface2",)):
    assert_brdf_close(A, GGX(alpha_x=0.4, alpha_y=0.4), resolution=RES, store=store,
                      surfaces=list(surfaces))


def test_rougher(brdfdiff_tables):
    far(brdfdiff_tables)


@pytest.mark.parametrize("label", ["a b", "a_b"])  # two ids sanitised alike
def test_ids(brdfdiff_tables, label):
    far(brdfdiff_tables)


def test_a_test_with_a_very_long_name_that_would_not_fit_in_sixty_characters(brdfdiff_tables):
    far(brdfdiff_tables)


def test_twice(brdfdiff_tables):
    with pytest.raises(AssertionError):
        far(brdfdiff_tables)
    far(brdfdiff_tables, surfaces=["surface2", "sphere"])


class TestGroup:
    @pytest.mark.parametrize("alpha", [0.4])
    def test_method(self, brdfdiff_tables, alpha):
        far(brdfdiff_tables)
"""


def test_map_names_are_short_unique_and_readable(pytester, request, tables_dir):
    pytester.makepyfile(test_many_maps=MANY)
    result = pytester.runpytest(*_plugin_args(request), "--brdfdiff-tables", str(tables_dir),
                                "--brdfdiff-maps", "maps", "-p", "no:cacheprovider")
    result.assert_outcomes(failed=6)
    root = pytester.path / "maps"
    files = sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())
    assert files and max(len(f) for f in files) <= testing.MAX_MAP_PATH, files
    folders = sorted(p.name for p in root.iterdir())
    # one folder per failing call (7: test_twice failed twice), none shared
    assert len(folders) == 7, folders
    assert "test_many_maps.test_rougher" in folders
    assert "test_many_maps.test_twice" in folders and "test_many_maps.test_twice-2" in folders
    assert "TestGroup.test_method-0.4" in folders  # the module left out: too long
    ids = [f for f in folders if "test_ids" in f]
    assert "test_many_maps.test_ids-a_b" in ids and len(ids) == 2
    (hashed,) = set(ids) - {"test_many_maps.test_ids-a_b"}  # the second one, with a hash
    assert hashed.startswith("test_ids-") and hashed.endswith("-a_b") and len(hashed) == 19
    (long,) = [f for f in folders if f.startswith("test_a_test_with")]
    assert len(long) < 40 and long[-7] == "-"  # cut, with a short hash
    # inside: <surface>-<map>, the blind-spot picture with the maps
    for folder in folders:
        names = {p.name for p in (root / folder).iterdir()}
        surfaces = ["surface2", "sphere"] if folder.endswith("twice-2") else ["surface2"]
        for s in surfaces:
            assert {f"{s}-ref.png", f"{s}-test.png", f"{s}-delta_e2000.png",
                    f"{s}-delta_e2000.exr", f"{s}-blindspot.png"} <= names, (folder, names)
            with Image.open(root / folder / f"{s}-blindspot.png") as im:
                im.load()  # a real PNG that decodes
                assert im.format == "PNG" and im.width > 600 and im.height > 300
    out = result.stdout.str()
    for folder in set(folders) - {"test_many_maps.test_twice"}:  # that one: pytest.raises
        assert f"maps: 13 file(s) in {root / folder}\n" in out or folder.endswith("twice-2")
    assert f"maps: 26 file(s) in {root / 'test_many_maps.test_twice-2'}\n" in out
