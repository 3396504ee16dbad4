"""Measured formats: round trips through real files, validation of damaged files, detection."""

import hashlib
import math

import h5py
import numpy as np
import pytest

from brdfdiff.brdf import (
    BRDFError,
    detect_format,
    load_brdf,
    load_brdf_bytes,
    parse_material,
    read_grid,
    read_merl,
    read_utia,
    write_grid,
    write_merl,
    write_utia,
)
from brdfdiff.brdf.measured.grid import default_phi_axis, default_theta_axis
from brdfdiff.brdf.measured.merl import merl_expected_size
from brdfdiff.brdf.measured.utia import UTIA_NBYTES, utia_axes, write_utia_array

RNG = np.random.default_rng(42)

ANISO = parse_material({"lobes": [
    {"model": "lambert", "params": {"albedo": [0.2, 0.3, 0.4]}},
    {"model": "ggx", "params": {"alpha_x": 0.4, "alpha_y": 0.8, "f0": [0.9, 0.6, 0.3]}}]})
ISO = parse_material({"lobes": [
    {"model": "lambert", "params": {"albedo": [0.2, 0.3, 0.4]}},
    {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3, "f0": 0.5}}]})


def random_angles(n, theta_max_deg):
    t = math.radians(theta_max_deg)
    return [RNG.uniform(0, t, n), RNG.uniform(-7, 7, n), RNG.uniform(0, t, n),
            RNG.uniform(-7, 7, n)]


def errors(reference, approx, angles):
    r = reference.evaluate(*angles).astype(np.float64)
    q = approx.evaluate(*angles).astype(np.float64)
    rel_rms = math.sqrt(((q - r) ** 2).mean() / (r ** 2).mean())
    rel_max = np.abs(q - r).max() / r.max()
    return rel_rms, rel_max


@pytest.fixture(scope="module")
def utia_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("utia") / "aniso.bin"
    write_utia(path, ANISO)
    return path


@pytest.fixture(scope="module")
def merl_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("merl") / "iso.binary"
    write_merl(path, ISO)
    return path


@pytest.fixture(scope="module")
def grid_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("grid") / "aniso.h5"
    write_grid(path, ANISO, description="lambert + anisotropic ggx")
    return path


# ------------------------------------------------------------------------------------ UTIA

def test_utia_round_trip_exact_at_nodes(utia_file):
    assert utia_file.stat().st_size == UTIA_NBYTES
    brdf = read_utia(utia_file)
    theta, phi = utia_axes()
    n = 50000
    a = [RNG.choice(theta, n), RNG.choice(phi, n) + 2 * np.pi * RNG.integers(-2, 3, n),
         RNG.choice(theta, n), RNG.choice(phi, n)]
    np.testing.assert_allclose(brdf.evaluate(*a), ANISO.evaluate(*a), rtol=1e-5, atol=1e-7)


def test_utia_layout_is_channel_theta_i_phi_i_theta_v_phi_v(utia_file):
    raw = np.fromfile(utia_file, dtype="<f8").reshape(3, 6, 48, 6, 48)
    theta, phi = utia_axes()
    f = ANISO.evaluate([theta[2]], [phi[5]], [theta[4]], [phi[40]])[0]
    np.testing.assert_allclose(raw[:, 2, 5, 4, 40], f, rtol=1e-6)


def test_utia_interpolation_error(utia_file):
    brdf = read_utia(utia_file)
    # Measured for this material (15 deg / 7.5 deg grid, theta <= 75 deg): relative RMS error
    # 1.4 %, largest error 7.4 % of the peak value. Bounds leave a small margin.
    rel_rms, rel_max = errors(ANISO, brdf, random_angles(200000, 75))
    assert rel_rms < 0.02 and rel_max < 0.10, (rel_rms, rel_max)


def test_utia_extrapolates_beyond_75_and_clamps_to_zero(tmp_path):
    values = np.zeros((3, 6, 48, 6, 48))
    values[:, :, :, 4, :] = 1.0  # theta_v = 60
    values[:, :, :, 5, :] = 0.4  # theta_v = 75 -> extrapolated: 0.1 at 82.5, < 0 beyond 85
    write_utia_array(tmp_path / "ramp.bin", values)
    brdf = read_utia(tmp_path / "ramp.bin")
    f = brdf.evaluate(np.full(3, 0.3), np.zeros(3), np.radians([67.5, 82.5, 89.9]), np.zeros(3))
    np.testing.assert_allclose(f[:, 0], [0.7, 0.1, 0.0], atol=1e-5)
    assert (f >= 0).all()


def test_utia_negative_values_are_clamped_and_counted(tmp_path):
    values = np.full((3, 6, 48, 6, 48), 0.1)
    values[0, 0, 0, 0, :5] = -0.2
    write_utia_array(tmp_path / "neg.bin", values)
    brdf = read_utia(tmp_path / "neg.bin")
    assert brdf.describe()["negative_values_clamped"] == 5
    assert (brdf.evaluate([0.0], [0.0], [0.0], [0.0]) >= 0).all()


def test_utia_srgb_encoding_option(utia_file):
    lin = read_utia(utia_file)
    srgb = read_utia(utia_file, encoding="srgb")
    a = [[0.0], [0.0], [0.0], [0.0]]
    v = lin.evaluate(*a).astype(np.float64)
    expected = np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)
    np.testing.assert_allclose(srgb.evaluate(*a), expected, rtol=1e-5)


# ------------------------------------------------------------------------------------ grid

def test_grid_round_trip(grid_file):
    brdf = load_brdf(grid_file)
    rec = brdf.describe()
    assert rec["format"] == "brdfdiff-grid" and rec["shape"] == [16, 48, 16, 48]
    assert rec["sha256"] == hashlib.sha256(grid_file.read_bytes()).hexdigest()
    th, ph = default_theta_axis(), default_phi_axis()
    n = 20000
    a = [RNG.choice(th, n), RNG.choice(ph, n), RNG.choice(th, n), RNG.choice(ph, n)]
    np.testing.assert_allclose(brdf.evaluate(*a), ANISO.evaluate(*a), rtol=1e-5, atol=1e-7)
    # Measured (16 x 48 x 16 x 48 grid, theta in [2.8, 87.2] deg, random directions with
    # theta <= 85 deg): relative RMS error 2.6 %, largest error 18 % of the peak (near grazing,
    # where the GGX lobe is steep in theta).
    rel_rms, rel_max = errors(ANISO, brdf, random_angles(200000, 85))
    assert rel_rms < 0.035 and rel_max < 0.22, (rel_rms, rel_max)


def test_grid_layout_and_attributes(grid_file):
    with h5py.File(grid_file) as fh:
        assert fh.attrs["format"] == "brdfdiff-grid" and fh.attrs["schema_version"] == 1
        assert fh["rgb"].shape == (16, 48, 16, 48, 3) and fh["rgb"].dtype == np.float32
        assert fh["theta_i"].dtype == np.float64
        value = fh["rgb"][3, 7, 11, 30]
        args = [[fh["theta_i"][3]], [fh["phi_i"][7]], [fh["theta_v"][11]], [fh["phi_v"][30]]]
    np.testing.assert_allclose(value, ANISO.evaluate(*args)[0], rtol=1e-6)


def _edit_grid(src, dst, edit):
    dst.write_bytes(src.read_bytes())
    with h5py.File(dst, "r+") as fh:
        edit(fh)


@pytest.mark.parametrize("edit,message", [
    (lambda fh: fh.attrs.__setitem__("format", "other"), "attribute 'format' is 'other'"),
    (lambda fh: fh.attrs.__setitem__("schema_version", 7), "attribute 'schema_version' is 7"),
    (lambda fh: fh.__delitem__("phi_v"), "missing dataset 'phi_v'"),
    (lambda fh: fh["rgb"].__setitem__((0, 0, 0, 0, 0), np.nan), "dataset 'rgb': 1 non-finite"),
    (lambda fh: fh["rgb"].__setitem__((0, 0, 0, 0, 1), -1.0), "dataset 'rgb' has 1 negative"),
    (lambda fh: fh["theta_i"].__setitem__(3, 0.0), "dataset 'theta_i' must be strictly"),
])
def test_grid_damaged_files_refused(grid_file, tmp_path, edit, message):
    bad = tmp_path / "bad.h5"
    _edit_grid(grid_file, bad, edit)
    with pytest.raises(BRDFError) as err:
        read_grid(bad)
    assert str(err.value).startswith("bad.h5: ") and message in str(err.value), str(err.value)


# ------------------------------------------------------------------------------------ MERL

def test_merl_round_trip(merl_file):
    data = merl_file.read_bytes()
    assert len(data) == 34992012
    assert tuple(np.frombuffer(data[:12], "<i4")) == (90, 90, 180)
    brdf = read_merl(merl_file)
    assert brdf.describe()["missing_samples"] > 0  # below-horizon bins written as -1
    # Nearest-bin lookup of the reference reader. Measured for this material (theta <= 80 deg):
    # relative RMS error 2.0 %, largest error 6.3 % of the peak.
    rel_rms, rel_max = errors(ISO, brdf, random_angles(200000, 80))
    assert rel_rms < 0.03 and rel_max < 0.08, (rel_rms, rel_max)


def test_merl_is_isotropic_and_reciprocal(merl_file):
    brdf = read_merl(merl_file)
    a = random_angles(20000, 80)
    f = brdf.evaluate(*a)
    np.testing.assert_array_equal(f, brdf.evaluate(a[0], a[1] + 1.3, a[2], a[3] + 1.3))
    # reciprocity holds up to bin boundaries: > 99 % of the lookups hit the same bin
    g = brdf.evaluate(a[2], a[3], a[0], a[1])
    assert np.mean(np.all(f == g, axis=1)) > 0.99


def test_merl_scale_factors(tmp_path):
    const = parse_material({"model": "lambert", "params": {"albedo": 0.5}})
    write_merl(tmp_path / "c.binary", const)
    raw = np.frombuffer((tmp_path / "c.binary").read_bytes(), "<f8", offset=12).reshape(3, -1)
    valid = raw[0] >= 0
    np.testing.assert_allclose(raw[:, valid][:, 0] * [1 / 1500, 1.15 / 1500, 1.66 / 1500],
                               0.5 / np.pi, rtol=1e-6)


def test_merl_360_variant(tmp_path):
    write_merl(tmp_path / "full.binary", ISO, n_phi_d=360)
    brdf = load_brdf(tmp_path / "full.binary")
    assert brdf.describe()["dims"] == [90, 90, 360]
    rel_rms, rel_max = errors(ISO, brdf, random_angles(100000, 80))
    assert rel_rms < 0.03 and rel_max < 0.08


def test_merl_missing_samples_evaluate_to_zero(tmp_path):
    header = np.array([90, 90, 180], "<i4").tobytes()
    values = np.full(3 * 90 * 90 * 180, -1.0)
    (tmp_path / "empty.binary").write_bytes(header + values.tobytes())
    f = read_merl(tmp_path / "empty.binary").evaluate(*random_angles(1000, 80))
    assert (f == 0).all()


# ------------------------------------------------------------------------------- damaged files

def test_truncated_oversized_nan_files_refused(tmp_path, utia_file, merl_file):
    utia = utia_file.read_bytes()
    merl = merl_file.read_bytes()
    cases = {
        "short.bin": (utia[:-8], "short.bin: UTIA .bin file truncated: 1990648 bytes"),
        "long.bin": (utia + b"\0" * 8, "long.bin: UTIA .bin file oversized: 1990664 bytes"),
        "nan.bin": (np.full(UTIA_NBYTES // 8, np.nan).tobytes(),
                    "nan.bin: UTIA .bin values: 248832 non-finite values (248832 NaN, 0 Inf)"),
        "short.binary": (merl[:1000], "short.binary: MERL file truncated: 1000 bytes, expected "
                                      f"{merl_expected_size((90, 90, 180))}"),
        "long.binary": (merl + b"\0" * 16, "long.binary: MERL file oversized"),
        "tiny.binary": (b"\1\2", "tiny.binary: MERL file truncated: 2 bytes"),
        "dims.binary": (np.array([90, 90, 91], "<i4").tobytes() + merl[12:],
                        "dims.binary: MERL header dims (90, 90, 91) not supported"),
    }
    nan_merl = bytearray(merl)
    green_0 = 12 + 8 * 90 * 90 * 180 + 8 * 5
    nan_merl[green_0:green_0 + 8] = np.array([np.inf]).tobytes()
    cases["inf.binary"] = (bytes(nan_merl), "inf.binary: MERL values: 1 non-finite values "
                                            "(0 NaN, 1 Inf), first at green block")
    for name, (data, message) in cases.items():
        path = tmp_path / name
        path.write_bytes(data)
        for loader in (lambda p: load_brdf(p), lambda p: load_brdf_bytes(p.read_bytes(), p.name)):
            with pytest.raises(BRDFError) as err:
                loader(path)
            assert str(err.value).startswith(message), str(err.value)


def test_unknown_format_refused(tmp_path):
    (tmp_path / "x.dat").write_bytes(b"hello world" * 10)
    with pytest.raises(BRDFError) as err:
        load_brdf(tmp_path / "x.dat")
    assert str(err.value) == ("x.dat: unrecognised BRDF format (expected MERL .binary, "
                              "UTIA .bin, RGL .bsdf, brdfdiff .h5)")


def test_detection_from_content_without_extension(utia_file, merl_file, grid_file):
    assert detect_format(utia_file.read_bytes(), "upload") == "utia"
    assert detect_format(merl_file.read_bytes(), "upload") == "merl"
    assert detect_format(grid_file.read_bytes(), "upload.bin") == "brdfdiff-grid"
    assert detect_format(b"tensor_file\0" + b"\0" * 20, "x.bin") == "rgl"
    brdf = load_brdf_bytes(merl_file.read_bytes(), "upload")
    assert brdf.describe()["format"] == "merl" and brdf.describe()["file"] == "upload"


def test_writes_are_atomic(tmp_path, monkeypatch):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")

    class Boom(RuntimeError):
        pass

    def failing(*args, **kwargs):
        raise Boom

    bad = parse_material({"model": "lambert"})
    monkeypatch.setattr(bad, "evaluate", failing)
    with pytest.raises(Boom):
        write_grid(tmp_path / "out.h5", bad)
    write_utia(target, ISO)
    assert target.stat().st_size == UTIA_NBYTES
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]  # no temp files left
