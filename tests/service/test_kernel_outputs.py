"""Today's kernels against outputs recorded before kernels were prebuilt (issue 30).

``tests/data/kernel_outputs.npz`` was written by ``bench/record_kernel_outputs.py`` at commit
8bcaace with numba's just-in-time kernels.  However kernels are built now (prebuilt into the
wheel, loaded from a cache, compiled on first use), tables must be bit-identical and renders,
maps and metrics equal to float32 rounding.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def recorded_and_now():
    spec = importlib.util.spec_from_file_location(
        "record_kernel_outputs", ROOT / "bench" / "record_kernel_outputs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with np.load(ROOT / "tests" / "data" / "kernel_outputs.npz") as f:
        recorded = {k: f[k] for k in f.files}
    return recorded, mod.record()


def test_same_outputs_are_recorded(recorded_and_now):
    recorded, now = recorded_and_now
    assert sorted(now) == sorted(recorded)


def test_tables_are_bit_identical(recorded_and_now):
    recorded, now = recorded_and_now
    keys = [k for k in recorded if k.startswith("table/")]
    assert len(keys) == 12
    for k in keys:
        assert bytes(now[k]) == bytes(recorded[k]), k


def test_renders_maps_and_metrics_equal_to_float32_rounding(recorded_and_now):
    recorded, now = recorded_and_now
    keys = [k for k in recorded if not k.startswith("table/")]
    assert any(k.endswith("/reference_linear") for k in keys)
    assert any("/map_" in k for k in keys)
    for k in keys:
        a, b = now[k], recorded[k]
        assert a.shape == b.shape, k
        scale = float(np.max(np.abs(b))) if b.size else 0.0
        # float32 rounding, relative to the array's own scale (a render's dark pixels and
        # a metric near 0 are judged against the largest value, not against themselves)
        np.testing.assert_allclose(a, b, rtol=2e-5, atol=2e-6 * scale, err_msg=k)
