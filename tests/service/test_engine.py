"""The engine's compare() and render() on real tables built in a temporary store."""

import numpy as np
import pytest

from brdfdiff.brdf import parse_material
from brdfdiff.engine import compare, render
from brdfdiff.table_store import TableStore

SIZE = (160, 120)


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return TableStore(directory=tmp_path_factory.mktemp("store"))


def ggx(ax, ay=0.3, f0=0.04):
    return parse_material({"model": "ggx", "params": {"alpha_x": ax, "alpha_y": ay, "f0": f0}})


def test_identical_brdfs_are_perfect(store):
    ref = ggx(0.1)
    r = compare(ref, ggx(0.1), surfaces=["surface2", "sphere"], resolution=SIZE,
                metrics=["rmse", "psnr", "delta_e2000", "ssim", "c_ssim", "flip"], store=store)
    for s in r.surfaces.values():
        m = s.metrics
        assert m["rmse"] == 0 and m["delta_e2000"] == 0 and m["flip"] == 0
        assert m["ssim"] == pytest.approx(1.0) and m["c_ssim"] == pytest.approx(0.0)
    js = r.to_json()
    assert js["surfaces"]["surface2"]["metrics"]["psnr"] == "inf"


def test_metrics_grow_with_the_difference(store):
    ref = ggx(0.1)
    previous = None
    for ax in (0.11, 0.15, 0.25):
        m = compare(ref, ggx(ax), surfaces=["surface2"], resolution=SIZE,
                    store=store).surfaces["surface2"].metrics
        if previous:
            assert m["delta_e2000"] > previous["delta_e2000"]
            assert m["rmse"] > previous["rmse"]
            assert m["ssim"] < previous["ssim"]
            assert m["c_ssim"] > previous["c_ssim"]
        previous = m


def test_reproducibility_record(store):
    r = compare(ggx(0.1), ggx(0.2), surfaces=["surface1"], resolution=SIZE, store=store)
    rep = r.to_json()["reproducibility"]
    table = rep["tables"]["surface1"]
    assert table["width"] == 160 and len(table["content_digest"]) == 64
    assert rep["display"]["percentile"] == 99.0
    info = rep["metrics"]["surface1"]["metrics"]["ssim"]
    assert info["implementation"] and info["version"] and info["data_range"] == 1.0
    assert r.reference["model"] == "ggx"


def test_maps_and_renders(store):
    r = compare(ggx(0.1), ggx(0.2), surfaces=["surface3"], resolution=SIZE,
                maps=["delta_e2000", "ssim", "flip", "abs_diff"], store=store)
    s = r.surfaces["surface3"]
    assert set(s.maps) == {"delta_e2000", "ssim", "flip", "abs_diff"}
    for m in s.maps.values():
        assert m.shape == (120, 160)
    image, st = render(ggx(0.1), "surface3", SIZE, store=store)
    np.testing.assert_array_equal(image, s.reference_linear)


def test_errors_name_the_problem(store):
    with pytest.raises(LookupError, match="teapot"):
        compare(ggx(0.1), ggx(0.2), surfaces=["teapot"], store=store)
    with pytest.raises(ValueError, match="unknown metric 'nope'"):
        compare(ggx(0.1), ggx(0.2), surfaces=["sphere"], metrics=["nope"], resolution=SIZE,
                store=store)
    with pytest.raises(ValueError, match="resolution"):
        compare(ggx(0.1), ggx(0.2), surfaces=["sphere"], resolution=(0, 10), store=store)


def test_store_writes_tables_once(store):
    store.get("blob", SIZE)
    path = store.path("blob", SIZE)
    assert path.name == "blob@160x120.h5" and path.is_file()
    mtime = path.stat().st_mtime_ns
    TableStore(directory=store.directory).get("blob", SIZE)
    assert path.stat().st_mtime_ns == mtime


def test_store_rebuilds_tables_of_another_renderer_version(tmp_path):
    import h5py

    from brdfdiff.precompute.render import RENDERER_VERSION

    store = TableStore(directory=tmp_path)
    path = store.path("sphere", SIZE)
    store.get("sphere", SIZE)
    with h5py.File(path, "r") as f:
        assert int(f.attrs["renderer_version"]) == RENDERER_VERSION
    with h5py.File(path, "r+") as f:  # as written before renderer_version existed
        del f.attrs["renderer_version"]
    kept = TableStore(directory=tmp_path, build_missing=False).get("sphere", SIZE)
    assert "renderer_version" not in kept.attrs  # a read-only store uses what it has
    TableStore(directory=tmp_path).get("sphere", SIZE)
    with h5py.File(path, "r") as f:
        assert int(f.attrs["renderer_version"]) == RENDERER_VERSION


def test_stack_metrics_are_the_mean_over_views(store):
    from brdfdiff.metrics import MetricContext, compute_metrics
    from brdfdiff.shading import shade

    ref, test = ggx(0.1), ggx(0.2)
    r = compare(ref, test, surfaces=["surface2-stack2"], resolution=SIZE, maps=["abs_diff"],
                store=store)
    s = r.surfaces["surface2-stack2"]
    views = store.view_shadings("surface2-stack2", SIZE)
    assert len(views) == 2 and len(s.views) == 2
    independent = [compute_metrics(MetricContext(shade(ref, st), shade(test, st), st.lit_mask))[
                       "values"]
                   for st in views]
    for key in ("delta_e2000", "ssim", "rmse"):
        assert s.metrics[key] == pytest.approx(np.mean([v[key] for v in independent]))
        assert [v[key] for v in s.views] == pytest.approx([v[key] for v in independent])
    assert s.reference_linear.shape == (240, 160, 3) and s.maps["abs_diff"].shape == (240, 160)
    table = store.get("surface2-stack2", SIZE)
    assert table.attrs["stack_size"] == 2
    # The union of two views covers more bins than either view alone.
    assert table.attrs["coverage_4d"] > max(table.attrs["coverage_4d_views"])
    assert r.to_json()["surfaces"]["surface2-stack2"]["table"]["aggregate"].startswith("mean")
