"""Difference maps and writers with real files; the maps against independent references."""

import numpy as np
import pytest

from brdfdiff.imageio import read_exr, read_png
from brdfdiff.maps import MAP_NAMES, heatmap_rgb, write_maps
from brdfdiff.metrics import METRICS, MetricContext, compute_metrics, difference_maps
from brdfdiff.metrics.perceptual import flip_evaluator_map
from brdfdiff.metrics.structural import skimage_ssim_map


def _imgs():
    rng = np.random.default_rng(0)
    a = rng.random((64, 80, 3)).astype(np.float32)
    b = np.clip(a + 0.05 * rng.standard_normal(a.shape), 0, None).astype(np.float32)
    return a, b


def test_maps_values_and_files(tmp_path):
    a, b = _imgs()
    ctx = MetricContext(a, b, None)
    vals = compute_metrics(ctx, ["delta_e2000", "flip"])["values"]
    maps = difference_maps(ctx)
    assert set(maps) == set(MAP_NAMES)
    # the maps reduce to the metric values ...
    assert float(maps["delta_e2000"].mean(dtype=np.float64)) == vals["delta_e2000"]
    assert float(maps["flip"].mean(dtype=np.float64)) == vals["flip"]
    # ... and agree with independent libraries, pixel by pixel
    r, t, _ = ctx.display
    de = METRICS["delta_e2000"].map(ctx, "reference")  # skimage rgb2lab + deltaE_ciede2000
    np.testing.assert_allclose(maps["delta_e2000"], de, atol=0.05)
    np.testing.assert_allclose(maps["flip"], flip_evaluator_map(r, t), atol=2e-3)
    y = [0.2126 * x[..., 0] + 0.7152 * x[..., 1] + 0.0722 * x[..., 2] for x in (r, t)]
    np.testing.assert_allclose(maps["ssim"], skimage_ssim_map(*y), atol=1e-4)
    np.testing.assert_allclose(maps["abs_diff"], np.abs(a - b).mean(2), rtol=1e-6)
    paths = write_maps(tmp_path, a, b, r, t, maps, prefix="x_")
    assert len(paths) == 4 + 2 * len(maps) and all(p.exists() for p in paths)
    np.testing.assert_array_equal(read_exr(tmp_path / "x_flip.exr"), maps["flip"])
    np.testing.assert_array_equal(read_exr(tmp_path / "x_ref.exr"), a)
    assert read_png(tmp_path / "x_test.png").shape == (64, 80, 3)
    assert read_png(tmp_path / "x_ssim.png").shape[1] == 80 + 70
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_identical_maps_and_heatmap_errors():
    a, _ = _imgs()
    maps = difference_maps(MetricContext(a, a, None))
    assert maps["delta_e2000"].max() == 0 and maps["flip"].max() == 0
    assert maps["ssim"].min() == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(ValueError):
        heatmap_rgb(np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="maps: unknown map .bogus.; valid: delta_e2000"):
        difference_maps(MetricContext(a, a, None), ["bogus"])
