"""Section 5.1 degradation filters on UTIA-layout data, and the file round trip."""

import numpy as np
import pytest

from brdfdiff.brdf import (
    BRDFError,
    apply_filter,
    degrade_file,
    parse_material,
    read_utia,
    read_utia_array,
    write_utia,
)
from brdfdiff.brdf.measured.utia import utia_axes

ANISO = parse_material({"lobes": [
    {"model": "lambert", "params": {"albedo": 0.2}},
    {"model": "ward", "params": {"rho_d": 0.0, "rho_s": 0.3, "alpha_x": 0.15, "alpha_y": 0.6}}]})


@pytest.fixture(scope="module")
def utia_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("filters") / "aniso.bin"
    write_utia(path, ANISO)
    return path


@pytest.fixture(scope="module")
def data(utia_path):
    return read_utia_array(utia_path)


@pytest.mark.parametrize("name", ["smoothing", "flattening", "resampling"])
def test_level_zero_is_identity(data, name):
    np.testing.assert_array_equal(apply_filter(data, name, 0), data)


def test_small_levels_are_identity(data):
    np.testing.assert_array_equal(apply_filter(data, "smoothing", 1.0), data)
    np.testing.assert_allclose(apply_filter(data, "resampling", 7.5), data)


@pytest.mark.parametrize("name,level", [("smoothing", 5), ("flattening", 0.5),
                                        ("resampling", 30)])
def test_filters_change_anisotropic_data_and_keep_energy(data, name, level):
    out = apply_filter(data, name, level)
    assert out.shape == data.shape and np.isfinite(out).all()
    assert not np.allclose(out, data)
    if name != "resampling":  # circular averages keep the azimuthal mean per theta pair
        np.testing.assert_allclose(out.mean(axis=(2, 4)), data.mean(axis=(2, 4)), rtol=1e-9)


def test_flattening_at_one_is_rotation_invariant(data):
    flat = apply_filter(data, "flattening", 1.0)
    for s in (1, 7, 23):
        rotated = np.roll(np.roll(flat, s, axis=2), s, axis=4)
        np.testing.assert_allclose(rotated, flat, rtol=1e-12)
    # the unfiltered anisotropic data is not
    assert not np.allclose(np.roll(np.roll(data, 5, axis=2), 5, axis=4), data)
    # and flattening an already isotropic table changes nothing
    np.testing.assert_allclose(apply_filter(flat, "flattening", 1.0), flat, rtol=1e-12)


def test_flattening_blends_linearly(data):
    half = apply_filter(data, "flattening", 0.5)
    full = apply_filter(data, "flattening", 1.0)
    np.testing.assert_allclose(half, 0.5 * (data + full), rtol=1e-12)


def test_smoothing_box_weights():
    impulse = np.zeros((1, 1, 48, 1, 48))
    impulse[0, 0, 0, 0, 0] = 1.0
    out = apply_filter(impulse, "smoothing", 3)
    plane = out[0, 0, :, 0, :]  # separable: box over phi_i times box over phi_v
    box = np.zeros(48)
    box[[47, 0, 1]] = 1 / 3
    np.testing.assert_allclose(plane, np.outer(box, box), atol=1e-15)
    # fractional width 2: taps 1/4, 1/2, 1/4
    half = apply_filter(impulse, "smoothing", 2)[0, 0, :, 0, 0]
    np.testing.assert_allclose(half[[47, 0, 1]], np.array([0.25, 0.5, 0.25]) * 0.5)
    np.testing.assert_allclose(out.sum(), 1.0)  # circular: nothing lost at the wrap


def test_resampling_keeps_coarse_nodes(data):
    out = apply_filter(data, "resampling", 30)  # every 4th sample of the 7.5 deg grid
    np.testing.assert_allclose(out[:, :, ::4, :, ::4], data[:, :, ::4, :, ::4], rtol=1e-12)
    # in between: linear interpolation of the coarse samples
    np.testing.assert_allclose(out[:, :, 2, :, 0],
                               0.5 * (data[:, :, 0, :, 0] + data[:, :, 4, :, 0]), rtol=1e-12)


@pytest.mark.parametrize("name,level,message", [
    ("blur", 1, "filter: unknown filter 'blur'"),
    ("flattening", 1.5, "filter level: 1.5 outside [0, 1] for flattening"),
    ("smoothing", float("nan"), "filter level: nan outside"),
    ("resampling", -3, "filter level: -3.0 outside [0, 180]"),
])
def test_bad_filter_arguments(data, name, level, message):
    with pytest.raises(BRDFError) as err:
        apply_filter(data, name, level)
    assert str(err.value).startswith(message), str(err.value)


def test_degrade_file(utia_path, tmp_path):
    out = tmp_path / "flat.bin"
    degrade_file(utia_path, out, "flattening", 1.0)
    brdf = read_utia(out)
    theta, phi = utia_axes()
    rng = np.random.default_rng(1)
    n = 2000
    a = [rng.choice(theta, n), rng.choice(phi, n), rng.choice(theta, n), rng.choice(phi, n)]
    f = brdf.evaluate(*a)
    g = brdf.evaluate(a[0], a[1] + np.radians(37.5), a[2], a[3] + np.radians(37.5))
    np.testing.assert_allclose(f, g, rtol=1e-5)
    with pytest.raises(BRDFError, match="flat.bin: UTIA .bin file truncated"):
        out.write_bytes(out.read_bytes()[:100])
        degrade_file(out, tmp_path / "x.bin", "smoothing", 3)
