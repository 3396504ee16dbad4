import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from brdfdiff.precompute.build import build_table
from brdfdiff.tables.schema import TableError, content_digest, read_table, table_info, write_table


@pytest.fixture(scope="module")
def small_surface2(recipes):
    return build_table(recipes["surface2"].with_size(160, 120))


def test_round_trip(tmp_path, small_surface2):
    path = write_table(tmp_path / "s2.h5", small_surface2)
    t = read_table(path)
    img = small_surface2.image
    for key in ("theta_i", "phi_i", "theta_v", "phi_v", "mask", "light_distance", "position",
                "normal", "tangent"):
        np.testing.assert_array_equal(t[key], getattr(img, key))
        assert t[key].shape[:2] == (120, 160)
    assert t["theta_i"].dtype == np.float32 and t["mask"].dtype == np.uint8
    assert t.attrs["coverage_4d"] == pytest.approx(small_surface2.coverage_4d)
    assert t.attrs["surface_params"]["nr"] == 14.5
    assert t.attrs["camera"]["fov_deg"] == 50.0 and t.attrs["camera"]["fov_axis"] == "vertical"
    assert t.attrs["tangent_field"] == "radial"
    assert t.digest == t.attrs["content_digest"]
    # The stored histogram is the one coverage_4d counts.
    assert np.count_nonzero(t["onion_histogram"]) / 13**4 == pytest.approx(t.attrs["coverage_4d"])


def test_schema_attributes_present(tmp_path, small_surface2):
    path = write_table(tmp_path / "s2.h5", small_surface2)
    with h5py.File(path) as f:
        for key in ("schema_version", "surface", "surface_params", "camera", "light", "width",
                    "height", "tangent_field", "coverage_4d", "dark_fraction", "generator"):
            assert key in f.attrs, key
        camera = json.loads(f.attrs["camera"])
        assert set(camera) >= {"position", "look_at", "up", "fov_deg", "fov_axis"}
        phi = f["phi_i"][()]
        assert np.nanmin(phi) >= 0 and np.nanmax(phi) < 2 * np.pi


def test_digest_is_layout_independent(tmp_path, small_surface2):
    a = write_table(tmp_path / "a.h5", small_surface2, compression=None)
    b = write_table(tmp_path / "b.h5", small_surface2, compression="gzip")
    assert a.read_bytes() != b.read_bytes()
    assert read_table(a).digest == read_table(b).digest


def test_info_summary(tmp_path, small_surface2):
    path = write_table(tmp_path / "s2.h5", small_surface2)
    info = table_info(path)
    assert info["surface"] == "surface2" and info["width"] == 160
    assert sum(info["pixels"].values()) == 160 * 120
    assert "local_frame" in info["conventions"]


def test_exception_mid_write_leaves_nothing(tmp_path, small_surface2, monkeypatch):
    """An error while writing leaves no file under the final name and no temporary file."""
    import brdfdiff.tables.schema as tables

    calls = {"n": 0}
    real = tables.content_digest

    def failing(data):
        calls["n"] += 1
        raise RuntimeError("disk full")

    monkeypatch.setattr(tables, "content_digest", failing)
    with pytest.raises(RuntimeError):
        write_table(tmp_path / "x.h5", small_surface2)
    monkeypatch.setattr(tables, "content_digest", real)
    assert calls["n"] == 1
    assert list(tmp_path.iterdir()) == []


def test_kill_mid_write_leaves_no_final_file(tmp_path):
    """SIGKILL during a large write: the final name never appears (only a temporary may)."""
    script = f"""
import time, numpy as np, brdfdiff.tables.schema as T
from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.recipes import shipped_recipes
t = build_table(shipped_recipes()["surface1"].with_size(64, 48))
big = 2400
for k in ("theta_i", "phi_i", "theta_v", "phi_v", "light_distance"):
    setattr(t.image, k, np.random.rand(big, big).astype(np.float32))
t.image.mask = np.ones((big, big), np.uint8)
for k in ("position", "normal", "tangent"):
    setattr(t.image, k, np.random.rand(big, big, 3).astype(np.float32))
print("ready", flush=True)
T.write_table({str(tmp_path / 'big.h5')!r}, t, compression="gzip")
print("done", flush=True)
"""
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    deadline = time.time() + 60
    while not any(p.name.endswith(".tmp") for p in tmp_path.iterdir()):
        assert time.time() < deadline
        time.sleep(0.01)
    time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "big.h5").exists()


def test_read_errors_name_the_problem(tmp_path):
    with pytest.raises(TableError, match="no such table"):
        read_table(tmp_path / "missing.h5")
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5 at all")
    with pytest.raises(TableError, match="not an HDF5 file"):
        read_table(bad)
    partial = tmp_path / "partial.h5"
    with h5py.File(partial, "w") as f:
        f["theta_i"] = np.zeros((2, 2), np.float32)
    with pytest.raises(TableError, match="missing dataset"):
        read_table(partial)


def test_unwritable_directory(tmp_path, small_surface2):
    with pytest.raises(TableError, match="does not exist"):
        write_table(tmp_path / "nope" / "x.h5", small_surface2)


def test_content_digest_changes_with_data(small_surface2):
    img = small_surface2.image
    data = {k: getattr(img, k) for k in ("theta_i", "phi_i", "theta_v", "phi_v", "mask")}
    d1 = content_digest(data)
    data["mask"] = data["mask"].copy()
    data["mask"][0, 0] ^= 1
    assert content_digest(data) != d1


def test_waves_table_round_trip(tmp_path, small_tables):
    """A small table of the new family (swirl field) is written and read back unchanged."""
    table = small_tables["waves"]
    t = read_table(write_table(tmp_path / "waves.h5", table))
    for key in ("theta_i", "phi_i", "theta_v", "phi_v", "mask", "position", "normal",
                "tangent"):
        np.testing.assert_array_equal(t[key], getattr(table.image, key))
    assert t.attrs["surface"] == "waves" and t.attrs["tangent_field"] == "swirl"
    assert t.attrs["surface_params"] == table.surface_params
    assert t.attrs["coverage_4d"] == pytest.approx(table.coverage_4d)
    assert table.coverage_4d > 0.1 and table.dark_fraction <= 0.1
