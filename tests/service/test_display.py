"""Closed-form tests for brdfdiff.display."""

import numpy as np
import pytest

from brdfdiff.display import DisplaySettings, srgb_decode, srgb_encode, to_display


def _srgb(x):
    return 12.92 * x if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055


def test_constant_image_maps_to_white():
    ref = np.full((8, 9, 3), 0.37, np.float32)
    test = np.full((8, 9, 3), 0.37 * 0.5, np.float32)
    r, t, info = to_display(ref, test, None)
    # Y of a grey pixel = its value; 99th percentile -> 1 so s = 1/0.37
    assert info["exposure_scale"] == pytest.approx(1 / 0.37, rel=1e-6)
    np.testing.assert_allclose(r, 1.0, atol=1e-6)
    np.testing.assert_allclose(t, _srgb(0.5), atol=1e-6)


def test_percentile_over_mask_and_clip():
    ref = np.zeros((10, 10, 3), np.float32)
    ref[:5] = 2.0
    mask = np.zeros((10, 10), bool)
    mask[:5] = True
    test = ref * 3
    r, t, info = to_display(ref, test, mask)
    assert info["exposure_scale"] == pytest.approx(0.5)
    np.testing.assert_allclose(r[:5], 1.0, atol=1e-6)
    np.testing.assert_allclose(t[:5], 1.0, atol=1e-6)  # clipped
    np.testing.assert_array_equal(r[5:], 0.0)


def test_explicit_exposure_and_black_fallback():
    ref = np.full((4, 4, 3), 0.1, np.float32)
    _, _, info = to_display(ref, ref, None, DisplaySettings(exposure=2.0))
    assert info["exposure_scale"] == 2.0 and info["exposure_source"] == "explicit"
    z = np.zeros((4, 4, 3), np.float32)
    r, _, info = to_display(z, z, None)
    assert info["exposure_source"] == "fallback_black" and info["exposure_scale"] == 1.0
    np.testing.assert_array_equal(r, 0.0)


def test_srgb_roundtrip_and_breakpoint():
    x = np.linspace(0, 1, 1001, dtype=np.float32)
    np.testing.assert_allclose(srgb_decode(srgb_encode(x)), x, atol=2e-6)
    assert float(srgb_encode(np.float32(0.0031308))) == pytest.approx(0.04045, abs=1e-5)


def test_bad_inputs():
    a = np.zeros((4, 4, 3), np.float32)
    with pytest.raises(ValueError, match="shape mismatch"):
        to_display(a, np.zeros((4, 5, 3), np.float32))
    b = a.copy()
    b[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        to_display(a, b)
    with pytest.raises(ValueError, match="percentile"):
        DisplaySettings(percentile=0)


def test_quantize_uint8_equals_the_numpy_expression():
    from brdfdiff.display import quantize_uint8

    rng = np.random.default_rng(5)
    x = rng.uniform(-0.2, 1.2, (37, 41, 3)).astype(np.float32)
    halves = ((np.arange(256, dtype=np.float32) + 0.5) / 255.0).astype(np.float32)  # ties
    for a in (x, halves, np.float32([0.0, 1.0, -0.0, 2.0]), x.astype(np.float64),
              halves.astype(np.float64)):
        expected = np.rint(np.clip(a, 0.0, 1.0) * 255.0).astype(np.uint8)  # in a's precision
        np.testing.assert_array_equal(quantize_uint8(a), expected)
    # float64 ties: values whose float64 product with 255 is exactly k + 1/2 (rint sends them
    # to the even code), found next to (k + 1/2) / 255
    near = (np.arange(255) + 0.5) / 255.0
    cands = np.concatenate([near, np.nextafter(near, 0), np.nextafter(near, 1)])
    ties64 = cands[cands * 255.0 == np.floor(cands * 255.0) + 0.5]
    assert ties64.size > 50
    np.testing.assert_array_equal(quantize_uint8(ties64), np.rint(ties64 * 255.0).astype(np.uint8))
    assert quantize_uint8(x).shape == x.shape and quantize_uint8(x).dtype == np.uint8


@pytest.mark.parametrize("n", [1, 2, 7, 1000, 100003])
def test_percentile_exact_equals_np_percentile_bit_for_bit(n):
    from brdfdiff.display import percentile_exact

    rng = np.random.default_rng(n)
    v = (rng.standard_normal(n) * rng.choice([1e-3, 1.0, 1e3], n)).astype(np.float32)
    if n > 10:
        v[: n // 10] = v[0]  # ties
        v[n // 10] = -0.0
    for q in (0, 1, 25, 50, 95, 99, 99.9, 100, 37.5):
        assert percentile_exact(v, q) == np.percentile(v, q), q
        got = percentile_exact(v, q, np.float64)
        assert got == np.percentile(v.astype(np.float64), q), q
        assert type(got) is np.float64
