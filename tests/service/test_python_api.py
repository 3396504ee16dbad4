"""The public Python API (``import brdfdiff``): the README example, user BRDFs, tables, the
gate as a function, and bad input named by field."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import brdfdiff
from brdfdiff.brdf import BRDFError

SMALL = (160, 120)
README = Path(__file__).resolve().parents[2] / "README.md"
LAMBERT = {"model": "lambert", "params": {"albedo": [0.5, 0.4, 0.3]}}
GGX_A = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
GGX_B = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    return tmp_path_factory.mktemp("api-tables")


def readme_python_example() -> str:
    """The code block of the README's "Python" section."""
    text = README.read_text()
    section = text.split("\n## Python", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert blocks, "the README's Python section has no ```python block"
    return blocks[0]


def test_readme_python_example_runs(tables, monkeypatch, capsys):
    monkeypatch.setenv("BRDFDIFF_TABLES", str(tables))
    namespace: dict = {}
    exec(compile(readme_python_example(), "README.md", "exec"), namespace)  # noqa: S102
    result = namespace["result"]
    assert isinstance(result, brdfdiff.CompareResult)
    doc = result.to_json()
    assert json.loads(json.dumps(doc)) == doc  # strict JSON


def _lambert_user(theta_i, phi_i, theta_o, phi_o):
    rho = np.array([0.5, 0.4, 0.3])
    out = np.broadcast_to(rho / math.pi, (len(theta_i), 3)).copy()
    out[(theta_i >= math.pi / 2) | (theta_o >= math.pi / 2)] = 0
    return out


class LambertObject:
    name = "lambert-object"

    def evaluate(self, theta_i, phi_i, theta_o, phi_o):
        return _lambert_user(theta_i, phi_i, theta_o, phi_o)


@pytest.mark.parametrize("user", [_lambert_user, LambertObject()], ids=["function", "object"])
def test_user_brdf_matches_the_same_analytic_model(tables, user):
    """A decoder's output given as a function equals the analytic spec it reproduces."""
    result = brdfdiff.compare(LAMBERT, user, surfaces="surface2", resolution=SMALL,
                              metrics=["rmse", "delta_e2000", "ssim"], tables=tables)
    m = result.surfaces["surface2"].metrics
    assert m["rmse"] == pytest.approx(0.0, abs=1e-7)
    assert m["delta_e2000"] == pytest.approx(0.0, abs=1e-3)
    assert m["ssim"] == pytest.approx(1.0, abs=1e-6)
    s = result.surfaces["surface2"]
    np.testing.assert_allclose(s.test_linear, s.reference_linear, rtol=1e-6, atol=1e-9)
    assert result.test["kind"] == "user"


def test_compare_forms_agree_and_to_json_is_the_cli_document(tables, tmp_path):
    """Spec dict, JSON file path and parsed BRDF give the same numbers; to_json() is what
    ``brdfdiff compare --json`` writes."""
    from brdfdiff.cli import main

    spec_file = tmp_path / "b.json"
    spec_file.write_text(json.dumps(GGX_B))
    paper = ["surface2"]  # about the input forms, not the default surface: named
    a = brdfdiff.compare(GGX_A, GGX_B, resolution=SMALL, tables=tables, surfaces=paper)
    b = brdfdiff.compare(brdfdiff.parse_brdf(GGX_A), spec_file, resolution=SMALL, tables=tables,
                         surfaces=paper)
    assert a.surfaces["surface2"].metrics == b.surfaces["surface2"].metrics
    out = tmp_path / "cli.json"
    import os

    old = os.environ.get("BRDFDIFF_TABLES")
    os.environ["BRDFDIFF_TABLES"] = str(tables)
    try:
        assert main(["compare", json.dumps(GGX_A), json.dumps(GGX_B), "--resolution",
                     "160x120", "--surface", "surface2", "--json", str(out)]) == 0
    finally:
        if old is None:
            os.environ.pop("BRDFDIFF_TABLES")
        else:
            os.environ["BRDFDIFF_TABLES"] = old
    cli = json.loads(out.read_text())
    api = a.to_json()
    assert cli["surfaces"]["surface2"]["metrics"] == api["surfaces"]["surface2"]["metrics"]
    assert cli.keys() == api.keys()


def test_identical_brdfs_give_zero_difference(tables):
    r = brdfdiff.compare(GGX_A, GGX_A, resolution=SMALL, tables=tables,
                         metrics=["rmse", "delta_e2000", "ssim"], surfaces=["surface2"])
    m = r.surfaces["surface2"].metrics
    assert m["rmse"] == 0.0 and m["delta_e2000"] == 0.0 and m["ssim"] == pytest.approx(1.0)


def test_render_is_the_compare_image(tables):
    img = brdfdiff.render(GGX_A, "surface2", SMALL, tables=tables)
    r = brdfdiff.compare(GGX_A, GGX_B, resolution=SMALL, tables=tables, metrics=["rmse"],
                         surfaces=["surface2"])
    assert img.shape == (120, 160, 3) and img.dtype == np.float32
    np.testing.assert_array_equal(img, r.surfaces["surface2"].reference_linear)


@pytest.mark.parametrize("bad, field, pattern", [
    (lambda ti, pi, to, po: np.zeros(len(ti)), "test", r"test: .*shape \(\d+,\), expected"),
    (lambda ti, pi, to, po: np.full((len(ti), 3), np.nan), "test", r"test: .*non-finite"),
    (lambda ti, pi, to, po: -np.ones((len(ti), 3)), "test", r"test: .*negative"),
    (lambda ti, pi, to, po: "nope", "test", r"test: .*returned str"),
    (lambda ti, pi, to, po: 1 / 0, "test", r"test: .*raised ZeroDivisionError"),
])
def test_bad_user_brdf_names_the_field(tables, bad, field, pattern):
    with pytest.raises(BRDFError, match=pattern):
        brdfdiff.compare(GGX_A, bad, resolution=SMALL, tables=tables, metrics=["rmse"])


@pytest.mark.parametrize("kwargs, exc, pattern", [
    ({"reference": 42}, TypeError, r"^reference: expected a spec dict"),
    ({"reference": {"model": "ggx", "params": {"alpha_x": 9}}}, BRDFError,
     r"^reference: params.alpha_x"),
    ({"test": "/no/such/file.binary"}, BRDFError, r"^test: .*cannot read"),
    ({"surfaces": ["nowhere"]}, LookupError, r"^surfaces: unknown surface 'nowhere'"),
    ({"surfaces": [3]}, TypeError, r"^surfaces: expected names"),
    ({"metrics": ["bogus"]}, ValueError, r"unknown metric 'bogus'"),
    ({"resolution": (0, 10)}, ValueError, r"^resolution: 0x10 outside"),
    ({"resolution": "big"}, ValueError, r"^resolution: expected 'WxH'"),
    ({"resolution": (1.5, 2)}, ValueError, r"^resolution: expected two integers"),
    ({"region": "everywhere"}, ValueError, r"^region: expected one of image, lit"),
])
def test_bad_arguments_name_the_field(tables, kwargs, exc, pattern):
    args = {"reference": GGX_A, "test": GGX_B, "resolution": SMALL, "tables": tables,
            "metrics": ["rmse"]} | kwargs
    with pytest.raises(exc, match=pattern):
        brdfdiff.compare(**args)


def test_check_returns_the_gate_report(tables, monkeypatch):
    monkeypatch.setenv("BRDFDIFF_TABLES", str(tables))
    passing = brdfdiff.check(GGX_A, GGX_A, fail_above={"delta_e2000": 0.5},
                             resolution=SMALL)
    failing = brdfdiff.check(GGX_A, GGX_B, fail_above="delta_e2000=0.5", resolution=SMALL)
    assert passing.exit_code == 0 and failing.exit_code == 1
    with pytest.raises(TypeError, match=r"fail_above.delta_e2000: expected a number"):
        brdfdiff.check(GGX_A, GGX_B, fail_above={"delta_e2000": "x"})
    with pytest.raises(TypeError, match=r"^test: check\(\) takes file paths"):
        brdfdiff.check(GGX_A, _lambert_user)
    with pytest.raises(ValueError, match=r"^workers"):
        brdfdiff.check(GGX_A, GGX_B, workers=0)


def test_tables_list_build_load(tmp_path):
    names = {t["name"]: t for t in brdfdiff.list_tables(tmp_path)}
    assert {"sphere", "surface2", "surface2-stack4"} <= names.keys()
    assert names["surface2"]["kind"] == "table" and not names["surface2"]["built"]
    assert names["surface2-stack4"]["kind"] == "stack"
    path = brdfdiff.build_table("surface2", (80, 60), out=tmp_path)
    assert path == tmp_path / "surface2@80x60.h5" and path.is_file()
    assert path.stat().st_mode & 0o644 == 0o644  # an ordinary file, not mkstemp's 0600
    t = brdfdiff.load_table(path)
    assert (t.width, t.height) == (80, 60) and t.data["mask"].shape == (60, 80)
    by_name = brdfdiff.load_table("surface2", (80, 60), tables=tmp_path)
    assert by_name.digest == t.digest
    stack = brdfdiff.build_table("surface2-stack2", (40, 30), out=tmp_path)
    s = brdfdiff.load_table(stack)
    assert len(s.views) == 2 and s.data["mask"].shape == (60, 40)
    with pytest.raises(LookupError, match="^name: unknown surface"):
        brdfdiff.build_table("nowhere")
    with pytest.raises(ValueError, match="^name_or_path: .*no such table file"):
        brdfdiff.load_table(tmp_path / "missing.h5")


def test_import_is_lazy_and_versioned():
    import subprocess
    import sys

    code = ("import sys, brdfdiff; assert 'numba' not in sys.modules, 'numba imported'; "
            "print(brdfdiff.__version__); import os; "
            "print(os.environ.get('NUMBA_CACHE_DIR', 'unset'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={"PATH": "/usr/bin:/bin", "HOME": "/tmp/api-home",
                                          "BRDFDIFF_CACHE_DIR": "/tmp/api-cache"})
    version, cache = out.stdout.split()
    assert version == brdfdiff.__version__
    assert cache == "unset"  # the library sets nothing; the brdfdiff command does
    assert "compare" in dir(brdfdiff)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        brdfdiff.nothing  # noqa: B018
