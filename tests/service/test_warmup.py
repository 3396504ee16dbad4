"""``brdfdiff warmup`` and :func:`brdfdiff.warmup.warm`."""

from __future__ import annotations

import pytest

from brdfdiff.cli import main
from brdfdiff.table_store import TableStore
from brdfdiff.warmup import WarmupState, warm


def test_warm_builds_the_tables_and_reports_progress(tmp_path):
    state = WarmupState()
    store = TableStore(tmp_path)
    report = warm(store, surfaces=["sphere", "surface2-stack2"], resolution=(40, 30),
                  state=state, kernels=False)
    assert report["tables"] == ["sphere", "surface2-stack2"]
    assert (tmp_path / "sphere@40x30.h5").is_file()
    assert (tmp_path / "surface2-stack2@40x30.h5").is_file()
    doc = state.as_dict()
    assert doc["phase"] == "ready" and doc["done"] == doc["total"] == 2 and state.ended


def test_warm_failure_is_reported(tmp_path):
    state = WarmupState()
    try:
        warm(TableStore(tmp_path), surfaces=["nowhere"], state=state, kernels=False)
    except LookupError:
        pass
    assert state.phase == "failed" and "nowhere" in state.error and state.ended


def test_cli_warmup(tmp_path, capsys):
    rc = main(["warmup", "--tables-only", "--surface", "surface1", "--resolution", "40x30",
               "--tables", str(tmp_path)])
    assert rc == 0
    assert (tmp_path / "surface1@40x30.h5").is_file()
    assert "warm: 1 tables" in capsys.readouterr().out
    assert main(["warmup", "--surface", "nowhere", "--tables", str(tmp_path)]) == 2
    assert "unknown surface 'nowhere'" in capsys.readouterr().err


def test_version(capsys):
    import brdfdiff

    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.strip() == f"brdfdiff {brdfdiff.__version__}"


def test_synthetic_table_has_a_real_tables_layout(tmp_path):
    """The kernels compiled on the warm-up's synthetic table are the ones a real table uses:
    same datasets, dtypes and shapes."""
    from brdfdiff.warmup import synthetic_table

    real = TableStore(tmp_path).get("sphere", (48, 36))
    fake = synthetic_table((48, 36))
    for key in ("theta_i", "phi_i", "theta_v", "phi_v", "mask", "light_distance",
                "onion_histogram", "iso_histogram"):
        assert fake.data[key].dtype == real.data[key].dtype, key
        assert fake.data[key].shape == real.data[key].shape, key
    assert set(real.attrs) >= set(fake.attrs) >= {"coverage_4d", "coverage_iso"}
    # served under its own name, at its one size, beside (not instead of) the recipes
    store = TableStore(tmp_path / "none", build_missing=False)
    store.add("synthetic", fake)
    assert fake.attrs["name"] == "synthetic"
    assert store.shading("synthetic").index.size == (48 - 8) * (36 - 8)
    assert "synthetic" in store.servable_names() and "synthetic" not in store.names()
    with pytest.raises(LookupError, match="48x36 only"):
        store.shading("synthetic", (64, 48))
    with pytest.raises(LookupError, match="not built"):
        store.get("sphere", (48, 36))  # the sphere recipe is untouched


def test_kernels_only_and_the_warm_marker(tmp_path, monkeypatch, capsys):
    import numba

    from brdfdiff.infra import kernels

    # the marker lives beside the kernels of the cache this process's numba uses
    # (numba.config.CACHE_DIR, read at each call; the kernels defined already keep theirs)
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    assert not kernels.is_warm()
    assert main(["warmup", "--kernels-only"]) == 0
    assert kernels.is_warm()
    assert "kernel comparisons" in capsys.readouterr().out
    assert main(["warmup", "--kernels-only", "--tables-only"]) == 2
