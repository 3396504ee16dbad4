"""render / compare / degrade as real subprocesses writing real files."""

import json
import os
import subprocess
import sys

import numpy as np
import OpenEXR
import pytest
from PIL import Image

GGX = '{"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.3, "f0": 0.04}}'
GGX2 = '{"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.3, "f0": 0.04}}'


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    d = tmp_path_factory.mktemp("tables")
    return dict(os.environ, BRDFDIFF_TABLES=str(d))


def run(env, *args):
    return subprocess.run([sys.executable, "-m", "brdfdiff.cli", *args], capture_output=True,
                          text=True, env=env, timeout=600)


def test_render_exr_reads_back_with_openexr(env, tmp_path):
    out = tmp_path / "ggx.exr"
    r = run(env, "render", GGX, "--surface", "sphere", "--width", "160", "--height", "120",
            "--out", str(out))
    assert r.returncode == 0, r.stderr
    with OpenEXR.File(str(out)) as f:
        channels = f.channels()
        rgb = channels["RGB"].pixels if "RGB" in channels else np.stack(
            [channels[c].pixels for c in "RGB"], -1)
    from brdfdiff.brdf import load_brdf
    from brdfdiff.engine import render
    from brdfdiff.table_store import TableStore

    expected, _ = render(load_brdf(GGX), "sphere", (160, 120),
                         store=TableStore(directory=env["BRDFDIFF_TABLES"]))
    np.testing.assert_array_equal(np.asarray(rgb, np.float32), expected)
    assert expected.max() > 0


def test_render_png_is_a_viewable_image(env, tmp_path):
    out = tmp_path / "ggx.png"
    r = run(env, "render", GGX, "--surface", "surface2", "--width", "160", "--height", "120",
            "--out", str(out))
    assert r.returncode == 0, r.stderr
    with Image.open(out) as im:
        assert im.size == (160, 120) and im.mode in ("RGB", "RGBA")
        arr = np.asarray(im)
    assert arr.max() > 200 and arr.std() > 10


def test_compare_json_and_maps(env, tmp_path):
    js = tmp_path / "r.json"
    maps = tmp_path / "maps"
    r = run(env, "compare", GGX, GGX2, "--surface", "surface2", "--resolution", "160x120",
            "--json", str(js), "--maps", str(maps))
    assert r.returncode == 0, r.stderr
    assert "delta_e2000" in r.stdout and "surface2" in r.stdout
    data = json.loads(js.read_text())
    m = data["surfaces"]["surface2"]["metrics"]
    assert m["delta_e2000"] > 0 and 0 < m["ssim"] < 1
    assert data["reference"]["model"] == "ggx" and "reproducibility" in data
    names = {p.name for p in maps.iterdir()}
    for stem in ("surface2_delta_e2000", "surface2_ssim", "surface2_flip", "surface2_abs_diff"):
        assert f"{stem}.exr" in names and f"{stem}.png" in names
    assert not any(n.endswith(".tmp") for n in names)


def test_compare_one_reference_many_tests(env, tmp_path):
    """``compare REF TEST TEST``: one result per TEST, in order, each as a single compare."""
    js, js1 = tmp_path / "many.json", tmp_path / "one.json"
    ggx3 = '{"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3, "f0": 0.04}}'
    r = run(env, "compare", GGX, GGX2, ggx3, "--surface", "surface2", "--resolution", "160x120",
            "--json", str(js), "--maps", str(tmp_path / "maps"))
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("== TEST ") == 2 and "sees" in r.stdout  # blind spot on by default
    data = json.loads(js.read_text())
    assert len(data["results"]) == 2 and data["reference"]["model"] == "ggx"
    assert data["results"][0]["test"]["params"]["alpha_x"] == 0.2
    assert data["results"][1]["test"]["params"]["alpha_x"] == 0.3
    assert (tmp_path / "maps" / "test2" / "surface2_flip.png").is_file()
    r = run(env, "compare", GGX, ggx3, "--surface", "surface2", "--resolution", "160x120",
            "--json", str(js1))
    assert r.returncode == 0, r.stderr
    one = json.loads(js1.read_text())
    assert data["results"][1]["surfaces"]["surface2"]["metrics"] == \
        one["surfaces"]["surface2"]["metrics"]
    r = run(env, "compare", GGX, GGX2, ggx3, "--rank-surfaces", "--surface", "surface2",
            "--resolution", "160x120")
    assert r.returncode == 0 and r.stdout.count("== TEST ") == 2, r.stderr


def test_blind_spot_domain_flag(env, tmp_path):
    """Isotropic GGX pair: auto reports the isotropic domain, --blind-spot-domain 4d the 4D one;
    --rank-surfaces says which domain it ranks on."""
    js = tmp_path / "r.json"
    iso_a = '{"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}'
    iso_b = '{"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}'
    paper = ["--surface", "surface2"]  # about the blind-spot domain: the paper's surface
    r = run(env, "compare", iso_a, iso_b, *paper, "--resolution", "160x120", "--json", str(js))
    assert r.returncode == 0, r.stderr
    assert "isotropic domain" in r.stdout
    assert json.loads(js.read_text())["surfaces"]["surface2"]["blind_spot"]["domain"] == \
        "isotropic"
    r = run(env, "compare", iso_a, iso_b, *paper, "--resolution", "160x120", "--json", str(js),
            "--blind-spot-domain", "4d")
    assert r.returncode == 0, r.stderr
    assert json.loads(js.read_text())["surfaces"]["surface2"]["blind_spot"]["domain"] == "4d"
    r = run(env, "compare", iso_a, iso_b, "--rank-surfaces", "--surface", "surface2",
            "--surface", "sphere", "--resolution", "160x120", "--json", str(js))
    assert r.returncode == 0, r.stderr
    assert "coverage_iso" in r.stdout and "isotropic domain" in r.stdout
    doc = json.loads(js.read_text())
    assert doc["domain"] == "isotropic" and doc["samples_per_cell"] == 1
    assert {row["domain"] for row in doc["ranking"]} == {"isotropic"}
    bad = run(env, "compare", iso_a, iso_b, "--blind-spot-domain", "3d")
    assert bad.returncode == 2
    assert bad.stderr.strip() == ("brdfdiff: error: blind_spot_domain: expected one of auto, "
                                  "4d, isotropic, got '3d'")


def test_spec_file_argument(env, tmp_path):
    spec = tmp_path / "spec.json"
    spec.write_text(GGX)
    r = run(env, "compare", f"@{spec}", GGX, "--surface", "sphere", "--resolution", "160x120")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize(
    "args,needle",
    [
        (["compare", GGX, "missing.binary"], "missing.binary"),
        (["compare", GGX, GGX2, "--metrics", "bogus"], "unknown metric 'bogus'"),
        (["compare", GGX, '{"model": "ggx", "params": {"alpha_x": 5}}'], "alpha_x"),
        (["compare", GGX, GGX2, "--surface", "teapot"], "teapot"),
        (["compare", GGX, GGX2, "--resolution", "0x5"], "resolution"),
        (["render", GGX, "--out", "x.jpg"], ".exr"),
        (["degrade", "nope.bin", "out.bin", "--filter", "smoothing", "--level", "4"], "nope.bin"),
    ],
)
def test_bad_input_exit_2_one_line(env, tmp_path, args, needle):
    r = subprocess.run([sys.executable, "-m", "brdfdiff.cli", *args], capture_output=True,
                       text=True, env=env, cwd=tmp_path, timeout=600)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert not any(p.suffix in (".bin", ".jpg") for p in tmp_path.iterdir())
