"""The installed product: the wheel, installed into a fresh virtual environment outside the
checkout, used from an empty directory as a new user would (a CI job, a container)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONSTRAINTS = ROOT / ".ci" / "constraints.txt"
GGX_A = '{"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}'
GGX_B = '{"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}'


def test_every_package_folder_is_listed_in_pyproject():
    """A new subpackage folder must be mapped into the brdfdiff namespace, or the wheel
    silently lacks it."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapping = cfg["package-dir"]
    listed = set(cfg["packages"])
    found = set()
    for package, folder in mapping.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            found.add(".".join([package, *rel.parts]))
    assert found == listed, (sorted(found - listed), sorted(listed - found))


def _run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900, **kw)
    assert r.returncode == 0, f"{cmd}\nstdout:\n{r.stdout[-3000:]}\nstderr:\n{r.stderr[-3000:]}"
    return r


def _tree(directory: Path) -> dict[str, int]:
    return {str(p.relative_to(directory)): p.stat().st_mtime_ns
            for p in directory.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built from a clean copy of the source (the files git tracks or would
    track), as from a fresh clone: no stale build/ directory can leak into it."""
    import shutil

    src = tmp_path_factory.mktemp("src")
    listed = _run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT).stdout
    for rel in filter(None, listed.split("\0")):
        if (ROOT / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, src / rel)
    out = tmp_path_factory.mktemp("wheel")
    # the build environment's numba and numpy at CI's versions (PIP_CONSTRAINT reaches pip's
    # isolated build environment): the prebuilt kernels then serve the venv installed below
    env = dict(os.environ, PIP_CONSTRAINT=str(CONSTRAINTS))
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(src)],
         env=env)
    (path,) = out.glob("brdfdiff-*.whl")
    return path


@pytest.mark.slow
def test_wheel_holds_only_the_brdfdiff_namespace(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/", 1)[0] for n in names}
    assert {t for t in tops if not t.endswith(".dist-info")} == {"brdfdiff"}, tops
    for needed in ("brdfdiff/tables/recipes/surface2.json",
                   "brdfdiff/tables/recipes/stacks/surface2-stack4.json",
                   "brdfdiff/tables/FORMAT.md", "brdfdiff/web/index.html",
                   "brdfdiff/precompute/render.py", "brdfdiff/http/app.py",
                   "brdfdiff/__main__.py"):
        assert needed in names, needed
    assert not [n for n in names if n.endswith((".h5", ".pyc", ".tmp"))]
    # the kernels, compiled when the wheel was built (brdfdiff.precompute.prebuild), one
    # folder per package, with what they were built for
    kernels = [n for n in names if n.startswith("brdfdiff/_kernels/")]
    assert "brdfdiff/_kernels/BUILD.json" in kernels
    info = json.loads(zipfile.ZipFile(wheel).read("brdfdiff/_kernels/BUILD.json"))
    manifest = json.loads(zipfile.ZipFile(wheel).read("brdfdiff/infra/kernel_manifest.json"))
    assert info["kernels"] == len(manifest["kernels"]) > 50
    assert info["signatures"] == sum(len(k["signatures"]) for k in manifest["kernels"])
    indexes = [n for n in kernels if n.endswith(".nbi")]
    assert len(indexes) == info["kernels"], (len(indexes), info["kernels"])
    assert {n.split("/")[2] for n in indexes} >= {"brdfdiff.metrics", "brdfdiff.precompute",
                                                 "brdfdiff.brdf"}
    assert not [n for n in names if "__pycache__" in n]
    # machine code: a wheel for this Python and platform, not py3-none-any
    assert not wheel.name.endswith("-py3-none-any.whl"), wheel.name


@pytest.mark.slow
def test_installed_wheel_works_from_an_empty_directory(wheel, tmp_path):
    """Fresh venv, fresh user cache, empty working directory: build a table, compare on it,
    run the README's Python example; nothing is written into the installed package."""
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)])
    py = venv / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "-q", "-c", str(CONSTRAINTS), str(wheel)])
    site = Path(_run([str(py), "-c", "import brdfdiff, os; print(os.path.dirname("
                      "brdfdiff.__file__))"], cwd=tmp_path).stdout.strip())
    assert venv in site.parents and ROOT not in site.parents
    before = _tree(site)
    work = tmp_path / "empty"
    work.mkdir()
    home = tmp_path / "home"
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(home), "LANG": "C.UTF-8"}
    exe = str(venv / "bin" / "brdfdiff")

    version = _run([exe, "--version"], cwd=work, env=env).stdout.strip()
    assert re.fullmatch(r"brdfdiff \S+", version)
    built = _run([exe, "tables", "build", "--surface", "surface2", "--width", "160",
                  "--height", "120"], cwd=work, env=env)
    table = home / ".cache" / "brdfdiff" / "tables" / "surface2@160x120.h5"
    assert table.is_file(), built.stdout
    umask = os.umask(0o022)
    os.umask(umask)
    assert table.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600
    out = work / "result.json"
    _run([exe, "compare", GGX_A, GGX_B, "--surface", "surface2", "--resolution", "160x120",
          "--json", str(out)], cwd=work, env=env)
    doc = json.loads(out.read_text())
    assert doc["surfaces"]["surface2"]["metrics"]["delta_e2000"] > 0
    assert doc["reproducibility"]["brdfdiff"] == version.split()[1]

    readme = (ROOT / "README.md").read_text().split("\n## Python", 1)[1]
    example = re.findall(r"```python\n(.*?)```", readme, re.S)[0]
    (work / "example.py").write_text(example)
    r = _run([str(py), "example.py"], cwd=work, env=env)
    assert r.stdout.strip(), "the README example prints its results"

    # the recipes are found as package data; the kernels came from the wheel: nothing was
    # compiled into the user cache
    assert not list((home / ".cache" / "brdfdiff" / "numba").rglob("*.nbc"))
    assert _tree(site) == before, sorted(set(_tree(site)) ^ set(before))
    assert sorted(p.name for p in work.iterdir()) == ["example.py", "result.json"]
