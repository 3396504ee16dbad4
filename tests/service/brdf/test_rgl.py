"""RGL .bsdf tensor files: container, Marginal2D warp, evaluation against analytic GGX."""

import math
import struct

import numpy as np
import pytest

from brdfdiff.brdf import BRDFError, load_brdf, parse_material, read_rgl, tabulate_microfacet_rgl
from brdfdiff.brdf.measured.rgl import (
    build_warp,
    encode_tensor,
    marginal_invert,
    marginal_sample,
    parse_tensor,
)

RNG = np.random.default_rng(2018)


def ggx(ax, ay):
    return parse_material({"model": "ggx", "params": {"alpha_x": ax, "alpha_y": ay,
                                                      "f0": [0.9, 0.6, 0.3]}})


@pytest.fixture(scope="module")
def iso_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("rgl") / "ggx_iso_rgb.bsdf"
    tabulate_microfacet_rgl(path, ggx(0.3, 0.3), 0.3, 0.3)
    return path


@pytest.fixture(scope="module")
def aniso_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("rgl") / "ggx_aniso_rgb.bsdf"
    tabulate_microfacet_rgl(path, ggx(0.2, 0.5), 0.2, 0.5, n_phi_i=9)
    return path


def errors(reference, approx, n=100000, theta_max=math.pi / 3):
    a = [RNG.uniform(0, theta_max, n), RNG.uniform(-7, 7, n), RNG.uniform(0, theta_max, n),
         RNG.uniform(-7, 7, n)]
    r = reference.evaluate(*a).astype(np.float64)
    q = approx.evaluate(*a).astype(np.float64)
    return math.sqrt(((q - r) ** 2).mean() / (r ** 2).mean()), np.abs(q - r).max() / r.max()


def test_container_round_trip():
    fields = {"a": np.arange(5, dtype=np.float32), "bb": np.ones((2, 3), np.uint8),
              "c": np.linspace(0, 1, 7).reshape(7, 1)}
    data = encode_tensor(fields)
    assert data[:12] == b"tensor_file\0" and data[12:14] == bytes([1, 0])
    back = parse_tensor(data, "t.bsdf")
    for k, v in fields.items():
        assert back[k].dtype == v.dtype
        np.testing.assert_array_equal(back[k], v)


def test_isotropic_eval_matches_analytic_ggx(iso_file):
    brdf = load_brdf(iso_file)
    rec = brdf.describe()
    assert rec["format"] == "rgl" and rec["isotropic"] is True
    # Measured (32 x 32 vndf/rgb slices, 12 theta_i nodes, 64 x 64 ndf/sigma; random
    # directions with theta <= 60 deg): relative RMS error 0.7 %, largest error 7 % of the peak.
    rel_rms, rel_max = errors(ggx(0.3, 0.3), brdf)
    assert rel_rms < 0.015 and rel_max < 0.10, (rel_rms, rel_max)


def test_anisotropic_eval_matches_analytic_ggx(aniso_file):
    brdf = read_rgl(aniso_file)
    assert brdf.describe()["isotropic"] is False
    # Measured (9 phi_i nodes, otherwise as above): relative RMS error 2.0 %, largest 7.4 %.
    rel_rms, rel_max = errors(ggx(0.2, 0.5), brdf)
    assert rel_rms < 0.03 and rel_max < 0.10, (rel_rms, rel_max)


def test_zero_below_horizon_and_finite(iso_file):
    brdf = read_rgl(iso_file)
    t = np.array([0.0, 0.5, 1.5, np.pi / 2 - 1e-9, np.pi / 2, 2.0])
    g = [x.ravel() for x in np.meshgrid(t, [0.0, 2.0], t, [1.0, 4.0], indexing="ij")]
    f = brdf.evaluate(*g)
    assert np.isfinite(f).all() and (f >= 0).all()
    assert (f[(g[0] >= np.pi / 2) | (g[2] >= np.pi / 2)] == 0).all()


def test_warp_of_inverse_is_identity_with_parameter_interpolation():
    p0_values = np.array([-np.pi, 0.0, np.pi])
    p1_values = np.array([0.0, 0.4, 0.9, 1.4])
    density = RNG.uniform(0.1, 2.0, (3, 4, 9, 13))  # rows H = 9, columns W = 13
    warp = build_warp(density)
    n = 5000
    u = RNG.uniform(0, 1, (n, 2))
    p0 = RNG.uniform(-np.pi, np.pi, n)
    p1 = RNG.uniform(0, 1.4, n)
    s = marginal_invert(warp, p0_values, p1_values, p0, p1, u)
    assert (s >= -1e-12).all() and (s <= 1 + 1e-12).all()
    back = marginal_sample(warp, p0_values, p1_values, p0, p1, s)
    # tolerance 1e-5: like Mitsuba, sample() solves the quadratic by the linear formula when
    # the two interpolated row/column masses differ by < 1e-4 (relative); observed max 1.5e-6
    np.testing.assert_allclose(back, u, atol=1e-5)
    # and the other way round
    s2 = RNG.uniform(0.001, 0.999, (n, 2))
    u2 = marginal_sample(warp, p0_values, p1_values, p0, p1, s2)
    np.testing.assert_allclose(marginal_invert(warp, p0_values, p1_values, p0, p1, u2), s2,
                               atol=1e-5)


def test_warp_reproduces_the_bilinear_density():
    # uniform samples pushed through the warp follow the (bilinear) density
    density = np.zeros((1, 1, 2, 2))
    density[0, 0] = [[1.0, 3.0], [1.0, 3.0]]  # rows y, columns x: pdf(x) = (1 + 2x) / 2
    warp = build_warp(density)
    s = RNG.uniform(0, 1, (200000, 2))
    pts = marginal_sample(warp, [0.0], [0.0], np.zeros(len(s)), np.zeros(len(s)), s)
    assert abs(pts[:, 0].mean() - 7 / 12) < 3e-3  # E[x] for pdf (1 + 2x)/2 on [0, 1]
    assert abs(pts[:, 1].mean() - 0.5) < 3e-3


def _rewrite(src, dst, change):
    fields = {k: np.array(v) for k, v in parse_tensor(src.read_bytes(), src.name).items()}
    change(fields)
    dst.write_bytes(encode_tensor(fields))


@pytest.mark.parametrize("change,message", [
    (lambda f: f["rgb"].__setitem__((0, 0, 0, 3, 3), np.nan),
     "RGL field 'rgb': 1 non-finite values (1 NaN, 0 Inf)"),
    (lambda f: f.pop("vndf"), "RGL file lacks field 'vndf'"),
    (lambda f: f.__setitem__("spectra", f.pop("rgb")), "spectral RGL file"),
    (lambda f: f.__setitem__("ndf", f["ndf"].astype(np.float64)),
     "RGL field 'ndf' must be float32"),
    (lambda f: f.__setitem__("rgb", f["rgb"][:, :, :, :5]), "RGL field shapes inconsistent"),
    (lambda f: f["vndf"].__setitem__((0, 0, 0, 0), -1.0), "RGL field 'vndf' has negative"),
])
def test_damaged_rgl_files_refused(iso_file, tmp_path, change, message):
    bad = tmp_path / "bad.bsdf"
    _rewrite(iso_file, bad, change)
    with pytest.raises(BRDFError) as err:
        load_brdf(bad)
    assert str(err.value).startswith("bad.bsdf: ") and message in str(err.value), str(err.value)


def test_truncated_and_bad_magic_refused(iso_file, tmp_path):
    data = iso_file.read_bytes()
    cases = {"short.bsdf": (data[:-100], "short.bsdf: RGL tensor file truncated: field"),
             "header.bsdf": (data[:40], "header.bsdf: RGL tensor file truncated"),
             "magic.bsdf": (b"tensor_fileX" + data[12:], "magic.bsdf: RGL tensor file: bad magic"),
             "version.bsdf": (data[:12] + bytes([2, 0]) + data[14:],
                              "version.bsdf: RGL tensor file: unsupported version (2, 0)"),
             "count.bsdf": (data[:14] + struct.pack("<I", 99) + data[18:],
                            "count.bsdf: RGL tensor file")}
    for name, (content, message) in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(BRDFError) as err:
            load_brdf(tmp_path / name)
        assert str(err.value).startswith(message), str(err.value)
