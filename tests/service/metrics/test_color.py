"""CIEDE2000 against Sharma, Wu, Dalal (2005) Table 1, and CIELAB against colour-science."""

import colour
import numpy as np
import pytest

from brdfdiff.metrics.color import (
    WHITE_D65,
    delta_e76_map,
    delta_e2000_map,
    delta_e2000_pairs,
    srgb_to_lab,
)
from brdfdiff.metrics.colordiff import skimage_delta_e2000

# Sharma, Wu, Dalal, Color Res. Appl. 30(1):21-30, 2005, Table 1:
# L1, a1, b1, L2, a2, b2, ΔE00
SHARMA = np.array([
    [50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425],
    [50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615],
    [50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412],
    [50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
    [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
    [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
    [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
    [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
    [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
    [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
    [60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644],
    [63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630],
    [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
    [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
    [22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373],
    [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
    [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
    [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
    [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
    [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
])


def test_sharma_table():
    lab1, lab2, expected = SHARMA[:, :3], SHARMA[:, 3:6], SHARMA[:, 6]
    got = delta_e2000_pairs(lab1, lab2)
    np.testing.assert_allclose(got, expected, atol=5e-5)
    # symmetric in its arguments
    np.testing.assert_allclose(delta_e2000_pairs(lab2, lab1), expected, atol=5e-5)
    # second, independent reference (colour-science) and the reference implementation's formula
    np.testing.assert_allclose(got, colour.difference.delta_E_CIE2000(lab1, lab2), atol=1e-9)
    np.testing.assert_allclose(got, skimage_delta_e2000(lab1, lab2), atol=1e-9)


def test_random_pairs_match_colour():
    rng = np.random.default_rng(3)
    n = 20000
    lab1 = np.column_stack([rng.uniform(0, 100, n), rng.uniform(-120, 120, (n, 2))])
    lab2 = np.column_stack([rng.uniform(0, 100, n), rng.uniform(-120, 120, (n, 2))])
    lab2[::5, 1:] = 0.0  # zero chroma branch
    lab2[1::5] = lab1[1::5] + rng.normal(0, 1, (len(lab1[1::5]), 3))  # small differences
    ref = colour.difference.delta_E_CIE2000(lab1, lab2)
    np.testing.assert_allclose(delta_e2000_pairs(lab1, lab2), ref, atol=1e-8)
    np.testing.assert_allclose(
        delta_e2000_map(lab1[None].astype(np.float32), lab2[None].astype(np.float32))[0],
        colour.difference.delta_E_CIE2000(lab1.astype(np.float32).astype(float),
                                          lab2.astype(np.float32).astype(float)),
        atol=1e-4,
    )


def test_srgb_to_lab_matches_colour():
    rng = np.random.default_rng(0)
    rgb = rng.random((64, 64, 3)).astype(np.float32)
    rgb[0, :4] = [[0, 0, 0], [1, 1, 1], [1, 0, 0], [0.02, 0.01, 0.0]]
    ref = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(rgb.astype(float)), colour.XYZ_to_xy(WHITE_D65))
    np.testing.assert_allclose(srgb_to_lab(rgb), ref, atol=2e-4)
    np.testing.assert_allclose(srgb_to_lab(np.ones(3, np.float32)), [100, 0, 0], atol=1e-4)
    lab = srgb_to_lab(rgb)
    np.testing.assert_allclose(delta_e76_map(lab, lab), 0.0)


def test_shape_errors():
    with pytest.raises(ValueError, match="equal shapes"):
        delta_e2000_pairs(np.zeros((3, 3)), np.zeros((4, 3)))
