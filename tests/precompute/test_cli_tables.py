"""The `brdfdiff tables` commands, run as a real subprocess."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from brdfdiff.tables.schema import read_table


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "brdfdiff.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("tables")
    r = run("tables", "build", "--width", "160", "--height", "120", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_build_all_shipped(built):
    names = sorted(p.name for p in built.glob("*.h5"))
    assert names == [f"{n}@160x120.h5" for n in ("blob", "sphere", "surface1", "surface2",
                                                 "surface3")]
    assert not list(built.glob("*.tmp"))


def test_build_is_deterministic(built, tmp_path):
    r = run("tables", "build", "--surface", "surface2", "--width", "160", "--height", "120",
            "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    a = read_table(built / "surface2@160x120.h5")
    b = read_table(tmp_path / "surface2@160x120.h5")
    assert a.digest == b.digest
    np.testing.assert_array_equal(a["position"], b["position"])


def test_info(built):
    r = run("tables", "info", str(built / "surface1@160x120.h5"))
    assert r.returncode == 0
    info = json.loads(r.stdout)
    assert info["surface"] == "surface1" and info["height"] == 120
    assert 0 < info["coverage_4d"] < 1


def test_export_csv(built, tmp_path):
    out = tmp_path / "s1.csv"
    r = run("tables", "export", str(built / "surface1@160x120.h5"), "--csv", str(out))
    assert r.returncode == 0, r.stderr
    rows = np.loadtxt(out, delimiter=",", skiprows=2)
    t = read_table(built / "surface1@160x120.h5")
    assert rows.shape == (np.count_nonzero(t["mask"]), 7)
    x, y = rows[0, 0].astype(int), rows[0, 1].astype(int)
    assert rows[0, 3] == pytest.approx(np.degrees(t["theta_i"][y, x]), abs=1e-5)


def test_plot(built, tmp_path):
    out = tmp_path / "s2.png"
    r = run("tables", "plot", str(built / "surface2@160x120.h5"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    with Image.open(out) as im:
        assert im.size[0] > 800 and im.size[1] > 300


@pytest.mark.parametrize(
    "args,needle",
    [
        (["tables", "build", "--surface", "teapot"], "unknown surface teapot"),
        (["tables", "build", "--width", "0", "--height", "10"], "positive integer"),
        (["tables", "build", "--width", "-5", "--height", "10"], "positive integer"),
        (["tables", "build", "--width", "100"], "together"),
        (["tables", "build", "--out", "/proc/brdfdiff-out"], "/proc/brdfdiff-out"),
        (["tables", "info", "/nonexistent.h5"], "no such table"),
        (["tables", "frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_one_line_exit_2(args, needle, tmp_path):
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_recipe_outside_ranges_writes_nothing(tmp_path):
    recipe = {"name": "bad", "surface": "surface1", "surface_params": {"s": 0.5},
              "scene": {"rv": 0.6, "theta_v": 30, "phi_v": 0, "ri": 5, "theta_i": 20,
                        "phi_i": 0}}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(recipe))
    out = tmp_path / "out"
    r = run("tables", "build", "--recipe", str(path), "--out", str(out))
    assert r.returncode == 2
    assert "s=0.5 outside [0.02, 0.12]" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()
    recipe["surface_params"] = {}
    recipe["scene"]["rv"] = 3.0
    path.write_text(json.dumps(recipe))
    r = run("tables", "build", "--recipe", str(path), "--out", str(out))
    assert r.returncode == 2 and "rv=3 outside" in r.stderr
    assert not out.exists()


def test_stack_build_info_plot_export(tmp_path):
    """Stacks go through every `tables` command, like single tables."""
    from brdfdiff.tables.stackfile import read_stack_table

    r = run("tables", "build", "--surface", "surface2-stack2", "--width", "48", "--height",
            "36", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "2 views, union" in r.stdout
    path = tmp_path / "surface2-stack2@48x36.h5"
    stack = read_stack_table(path)
    umask = os.umask(0o022)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600
    info = run("tables", "info", str(path))
    assert info.returncode == 0, info.stderr
    doc = json.loads(info.stdout)
    assert doc["kind"] == "stack" and doc["stack_size"] == 2 and len(doc["views"]) == 2
    assert doc["coverage_4d"] == pytest.approx(stack.attrs["coverage_4d"])
    assert doc["coverage_4d"] >= max(v["coverage_4d"] for v in doc["views"])
    png = tmp_path / "s.png"
    assert run("tables", "plot", str(path), "--out", str(png)).returncode == 0
    assert Image.open(png).size[0] > 100
    csv = tmp_path / "s.csv"
    e = run("tables", "export", str(path), "--csv", str(csv))
    assert e.returncode == 0, e.stderr
    rows = np.loadtxt(csv, delimiter=",", skiprows=2)
    assert open(csv).read().splitlines()[1] == "view,x,y,mask,theta_i,phi_i,theta_v,phi_v"
    lit = sum(int((v.data["mask"] == 1).sum()) for v in stack.views)
    assert (rows[:, 3] == 1).sum() == lit
    assert set(rows[:, 0].astype(int)) == {0, 1} and rows[:, 2].max() < 36
    # a view's rows match that view's table
    v1 = rows[rows[:, 0] == 1]
    x, y = v1[:, 1].astype(int), v1[:, 2].astype(int)
    np.testing.assert_allclose(v1[:, 4], np.degrees(stack.views[1].data["theta_i"][y, x]),
                               atol=1e-5)


def test_waves_and_its_stacks_are_built_compared_and_checked(tmp_path):
    """The sixth family and its two stacks are shipped recipes: `tables build` builds them,
    `compare` and `check` accept them (issue 15's "done when")."""
    from brdfdiff.precompute.recipes import shipped_recipes, shipped_stacks

    assert shipped_recipes()["waves"].tangent_field == "swirl"
    stacks = shipped_stacks()
    assert len(stacks["waves-stack4"].views) == 4 and len(stacks["waves-stack8"].views) == 8
    out = tmp_path / "t"
    r = run("tables", "build", "--surface", "waves", "--surface", "waves-stack4",
            "--surface", "waves-stack8", "--width", "48", "--height", "36", "--out", str(out))
    assert r.returncode == 0, r.stderr
    for name in ("waves", "waves-stack4", "waves-stack8"):
        assert (out / f"{name}@48x36.h5").is_file(), name
    doc = json.loads(run("tables", "info", str(out / "waves-stack8@48x36.h5")).stdout)
    assert doc["kind"] == "stack" and doc["stack_size"] == 8
    env = dict(os.environ, BRDFDIFF_TABLES=str(tmp_path / "store"))
    ggx = '{"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.3, "f0": 0.04}}'
    ggx2 = '{"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.3, "f0": 0.04}}'
    js = tmp_path / "r.json"
    c = subprocess.run([sys.executable, "-m", "brdfdiff.cli", "compare", ggx, ggx2,
                        "--surface", "waves", "--surface", "waves-stack4", "--resolution",
                        "48x36", "--json", str(js)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert c.returncode == 0, c.stderr
    result = json.loads(js.read_text())["surfaces"]
    assert result["waves"]["metrics"]["delta_e2000"] > 0
    assert len(result["waves-stack4"]["views"]) == 4
    g = subprocess.run([sys.executable, "-m", "brdfdiff.cli", "check", ggx, ggx2,
                        "--surface", "waves-stack8", "--resolution", "48x36",
                        "--fail-above", "delta_e2000=50", "--quiet"], capture_output=True,
                       text=True, env=env, timeout=600)
    assert g.returncode == 0, g.stdout + g.stderr


def test_cli_families_are_the_surface_registry():
    from brdfdiff.cli.tables import FAMILIES
    from brdfdiff.precompute.surfaces import SURFACES

    assert FAMILIES == tuple(SURFACES)


def test_cli_objectives_are_the_optimizer_objectives():
    from brdfdiff.cli.tables import OBJECTIVE_NAMES
    from brdfdiff.precompute.optimize.objectives import OBJECTIVES

    assert OBJECTIVE_NAMES == tuple(OBJECTIVES)
