"""The one naming rule of table files, and what the store does with a file that does not fit."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from brdfdiff.tables.naming import (
    file_recipe_digest,
    parse_table_file_name,
    recipe_digest,
    table_file_name,
)

GGX_A = '{"model": "ggx", "params": {"alpha_x": 0.2}}'
GGX_B = '{"model": "ggx", "params": {"alpha_x": 0.3}}'


def run(*args, env=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "brdfdiff.cli", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=600)


def _listing(directory):
    return sorted(p.name for p in directory.iterdir())


def test_name_carries_the_size_and_parses_back():
    assert table_file_name("surface2", 640, 480) == "surface2@640x480.h5"
    assert parse_table_file_name("waves-stack4@160x120.h5") == ("waves-stack4", 160, 120)
    for other in ("surface2.h5", "surface2@0x480.h5", "surface2@640x480.h5.tmp", "x@6x.h5"):
        assert parse_table_file_name(other) is None, other


def test_recipe_digest_ignores_the_description_only(recipes):
    r = recipes["surface2"]
    d = recipe_digest(r)
    assert d == recipe_digest(r.to_json() | {"description": "another text"})
    assert d != recipe_digest(r.with_size(160, 120))
    moved = r.to_json()
    moved["scene"] = dict(moved["scene"], theta_i=moved["scene"]["theta_i"] + 1.0)
    assert d != recipe_digest(moved)


def test_built_table_records_its_recipe_digest(tmp_path, recipes, small_tables):
    from brdfdiff.tables.schema import read_table, table_info, write_table

    path = write_table(tmp_path / "t.h5", small_tables["surface2"])
    t = read_table(path, load_geometry=False)
    expected = recipe_digest(recipes["surface2"].with_size(160, 120))
    assert t.attrs["recipe_digest"] == expected == file_recipe_digest(t)
    assert table_info(path)["recipe_digest"] == expected


def test_tables_build_then_compare_reuses_and_never_overwrites(tmp_path):
    # issue 25's scenario: a table built on purpose at 160x120 is what the store reads at
    # 160x120, and a compare at 640x480 builds its own file beside it
    from brdfdiff.tables.schema import read_table

    d = tmp_path / "tables"
    r = run("tables", "build", "--surface", "surface2", "--width", "160", "--height", "120",
            "--out", str(d))
    assert r.returncode == 0, r.stderr
    small = d / "surface2@160x120.h5"
    assert _listing(d) == [small.name]
    digest = read_table(small, load_geometry=False).digest
    mtime = small.stat().st_mtime_ns
    env = dict(os.environ, BRDFDIFF_TABLES=str(d))
    r = run("render", GGX_A, "--surface", "surface2", "--width", "160", "--height", "120", "--out",
            str(tmp_path / "a.exr"), env=env)
    assert r.returncode == 0, r.stderr
    r = run("compare", GGX_A, GGX_B, "--surface", "surface2", "--resolution", "160x120",
            env=env)
    assert r.returncode == 0, r.stderr
    assert "built" not in r.stderr and "replacing" not in r.stderr, r.stderr
    assert _listing(d) == [small.name] and small.stat().st_mtime_ns == mtime
    r = run("compare", GGX_A, GGX_B, "--surface", "surface2", env=env)
    assert r.returncode == 0, r.stderr
    assert _listing(d) == ["surface2@160x120.h5", "surface2@640x480.h5"]
    assert read_table(small, load_geometry=False).digest == digest


def test_store_reports_a_file_of_another_size_and_replaces_it(tmp_path, small_tables, caplog):
    from brdfdiff.table_store import TableStore
    from brdfdiff.tables.schema import write_table

    d = tmp_path / "t"
    d.mkdir()
    # a 160x120 table under the 80x60 name (renamed by hand)
    write_table(d / "surface2@80x60.h5", small_tables["surface2"])
    strict = TableStore(d, build_missing=False)
    with pytest.raises(LookupError, match=r"surface2@80x60\.h5: not used, it holds 160x120"):
        strict.get("surface2", (80, 60))
    lines = []
    store = TableStore(d, log=lines.append)
    with caplog.at_level("WARNING", logger="brdfdiff.tables"):
        t = store.get("surface2", (80, 60))
    assert (t.width, t.height) == (80, 60)
    assert any("replacing" in line and "it holds 160x120" in line for line in lines), lines
    assert "it holds 160x120" in caplog.text


def test_store_reports_a_file_of_another_recipe(tmp_path, recipes, small_tables):
    from brdfdiff.precompute.build import build_table
    from brdfdiff.table_store import TableStore
    from brdfdiff.tables.schema import write_table

    d = tmp_path / "t"
    d.mkdir()
    other = recipes["surface1"].with_size(160, 120)
    other = type(other).from_json(other.to_json() | {"name": "surface2"})
    write_table(d / "surface2@160x120.h5", build_table(other))
    _, reasons = TableStore(d).check_file("surface2", (160, 120))
    assert len(reasons) == 1 and "another recipe" in reasons[0], reasons


def test_tables_list_says_what_the_store_uses(tmp_path, small_tables):
    from brdfdiff.tables.schema import write_table

    d = tmp_path / "t"
    d.mkdir()
    write_table(d / "surface2@160x120.h5", small_tables["surface2"])
    shutil.copy(d / "surface2@160x120.h5", d / "surface2.h5")  # an older brdfdiff's name
    write_table(d / "surface1@80x60.h5", small_tables["surface1"])  # wrong size for its name
    r = run("tables", "list", "--tables", str(d), "--json")
    assert r.returncode == 0, r.stderr
    rows = {row["file"]: row for row in json.loads(r.stdout)["files"]}
    assert rows["surface2@160x120.h5"]["used"] is True
    assert rows["surface2@160x120.h5"]["width"] == 160
    assert len(rows["surface2@160x120.h5"]["recipe_digest"]) == 64
    assert rows["surface2.h5"]["used"] is False and "no size" in rows["surface2.h5"]["why"]
    assert rows["surface1@80x60.h5"]["used"] is False
    assert "holds 160x120" in rows["surface1@80x60.h5"]["why"]
    text = run("tables", "list", "--tables", str(d))
    assert text.returncode == 0 and "surface2@160x120.h5" in text.stdout
    assert "not used" in text.stdout
    missing = run("tables", "list", "--tables", str(tmp_path / "nope"))
    assert missing.returncode == 2 and "no such table directory" in missing.stderr


def test_tables_build_says_when_it_replaces_a_file(tmp_path):
    d = tmp_path / "t"
    args = ("tables", "build", "--surface", "sphere", "--width", "40", "--height", "30",
            "--out", str(d))
    assert run(*args).returncode == 0
    again = run(*args)
    assert again.returncode == 0
    assert f"replacing {d / 'sphere@40x30.h5'}: it matches this recipe" in again.stderr
