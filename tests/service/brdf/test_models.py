"""Analytic models: reciprocity, energy bound, Lambert exactness, finiteness, fast math."""

import math

import numpy as np
import pytest
from numba import njit

from brdfdiff.brdf import MODELS, parse_material
from brdfdiff.infra.fastmath import atan2_vec as atan2
from brdfdiff.infra.fastmath import sincos_vec as sincos

RNG = np.random.default_rng(20160601)

# Parameter extremes of every model (corners of the valid box that respect the energy
# constraint kd + ks <= 1 etc.), plus the lobe width used by the albedo integrator.
EXTREMES = {
    "lambert": [({"albedo": 1.0}, 1.0), ({"albedo": 0.0}, 1.0)],
    "phong": [({"kd": 1.0, "ks": 0.0}, 1.0), ({"kd": 0.0, "ks": 1.0, "exponent": 0.0}, 1.0),
              ({"kd": 0.0, "ks": 1.0, "exponent": 10000.0}, 0.005),
              ({"kd": 0.5, "ks": 0.5, "exponent": 1.0}, 1.0)],
    "blinn_phong": [({"kd": 1.0, "ks": 0.0}, 1.0),
                    ({"kd": 0.0, "ks": 1.0, "exponent": 0.0}, 1.0),
                    ({"kd": 0.0, "ks": 1.0, "exponent": 10000.0}, 0.01),
                    ({"kd": 0.0, "ks": 1.0, "exponent": 1.0}, 1.0)],
    "ward": [({"rho_d": 0.0, "rho_s": 1.0, "alpha_x": 0.001, "alpha_y": 0.001}, 0.001),
             ({"rho_d": 0.0, "rho_s": 1.0, "alpha_x": 1.0, "alpha_y": 1.0}, 1.0),
             ({"rho_d": 0.0, "rho_s": 1.0, "alpha_x": 0.001, "alpha_y": 1.0}, (0.001, 1.0)),
             ({"rho_d": 1.0, "rho_s": 0.0}, 1.0)],
    "ggx": [({"alpha_x": 0.001, "alpha_y": 0.001, "f0": 1.0}, 0.001),
            ({"alpha_x": 1.0, "alpha_y": 1.0, "f0": 1.0}, 1.0),
            ({"alpha_x": 0.001, "alpha_y": 1.0, "f0": 1.0}, (0.001, 1.0))],
    "beckmann": [({"alpha_x": 0.001, "alpha_y": 0.001, "f0": 1.0}, 0.001),
                 ({"alpha_x": 1.0, "alpha_y": 1.0, "f0": 1.0}, 1.0),
                 ({"alpha_x": 1.0, "alpha_y": 0.001, "f0": 1.0}, (1.0, 0.001))],
    "ashikhmin_shirley": [({"rd": 1.0, "rs": 0.0}, 1.0),
                          ({"rd": 0.0, "rs": 1.0, "nu": 1.0, "nv": 1.0}, 1.0),
                          ({"rd": 0.0, "rs": 1.0, "nu": 10000.0, "nv": 10000.0}, 0.01),
                          ({"rd": 0.0, "rs": 1.0, "nu": 1.0, "nv": 10000.0}, (1.0, 0.01)),
                          ({"rd": 1.0, "rs": 1.0, "nu": 100.0, "nv": 100.0}, 0.1)],
}


def directional_albedo(brdf, theta_i, phi_i, width, n=640, p_max=1e3):
    """Directional albedo ``int f_r(wi, wo) cos(theta_o) dwo`` by a midpoint rule in slope space.

    ``wo`` is parametrised by the half vector ``h ~ (-p_x, -p_y, 1)``: ``dwo = 4 (wi.h) h_z^3
    dp_x dp_y``; ``p = width sinh(c)`` with ``c`` uniform on ``[-asinh(p_max/width), +]``
    resolves both a lobe of the given width and the wide (diffuse) tail. Checked against
    Lambert (exact albedo) in ``test_integrator_is_exact_for_lambert``.
    """
    wx, wy = (width, width) if np.isscalar(width) else width
    axes = []
    for w in (wx, wy):
        c_max = math.asinh(p_max / w)
        c = (np.arange(n) + 0.5) / n * 2 * c_max - c_max
        axes.append((w * np.sinh(c), w * np.cosh(c) * (2 * c_max / n)))
    (px, dx), (py, dy) = axes
    px, py = (g.ravel() for g in np.meshgrid(px, py, indexing="ij"))
    dp = np.outer(dx, dy).ravel()
    hz = 1 / np.sqrt(1 + px**2 + py**2)
    h = np.stack([-px * hz, -py * hz, hz])
    wi = np.array([math.sin(theta_i) * math.cos(phi_i), math.sin(theta_i) * math.sin(phi_i),
                   math.cos(theta_i)])
    d = wi @ h
    wo = 2 * d * h - wi[:, None]
    ok = (d > 0) & (wo[2] > 1e-12)
    wo = wo[:, ok]
    t_o = np.arccos(np.clip(wo[2], -1, 1))
    p_o = np.arctan2(wo[1], wo[0])
    m = ok.sum()
    f = brdf.evaluate(np.full(m, theta_i), np.full(m, phi_i), t_o, p_o).astype(np.float64)
    weight = wo[2] * 4 * d[ok] * hz[ok] ** 3 * dp[ok]
    return weight @ f


def test_integrator_is_exact_for_lambert():
    lam = parse_material({"model": "lambert", "params": {"albedo": [0.2, 0.5, 1.0]}})
    for theta in (0.0, 0.7, 1.4, 1.55):
        for width in (1.0, 0.01, 0.001):
            a = directional_albedo(lam, theta, 0.3, width)
            np.testing.assert_allclose(a, [0.2, 0.5, 1.0], rtol=2e-3)


def random_dirs(n, theta_max=math.pi / 2 - 1e-3):
    # cosine-ish spread plus some grazing samples
    t = RNG.uniform(0, theta_max, (4, n))
    t[1] = RNG.uniform(-10, 10, n)
    t[3] = RNG.uniform(-10, 10, n)
    return t


def all_lobes():
    for name, cases in EXTREMES.items():
        for params, width in cases:
            yield pytest.param(name, params, width, id=f"{name}-{params}")


@pytest.mark.parametrize("name,params,width", list(all_lobes()))
def test_reciprocity(name, params, width):
    brdf = parse_material({"model": name, "params": params})
    ti, pi_, to, po = random_dirs(20000)
    a = brdf.evaluate(ti, pi_, to, po)
    b = brdf.evaluate(to, po, ti, pi_)
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6 * max(1.0, float(a.max())))


# Energy bound: albedo <= 1 + 5e-3 (integrator error, see the Lambert check above: 2e-3).
ALBEDO_TOL = 5e-3


@pytest.mark.parametrize("name,params,width", list(all_lobes()))
def test_directional_albedo_at_most_one(name, params, width):
    brdf = parse_material({"model": name, "params": params})
    worst = 0.0
    for theta in (0.0, 0.5, 1.0, 1.3, 1.5, 1.56):
        for phi in (0.0, 0.9):
            worst = max(worst, float(directional_albedo(brdf, theta, phi, width).max()))
    assert worst <= 1.0 + ALBEDO_TOL, f"{name} {params}: albedo {worst}"


def test_lambert_is_albedo_over_pi_exactly():
    albedo = [0.1, 0.55, 0.9]
    brdf = parse_material({"model": "lambert", "params": {"albedo": albedo}})
    ti, pi_, to, po = random_dirs(1000)
    f = brdf.evaluate(ti, pi_, to, po)
    expected = (np.asarray(albedo) / np.pi).astype(np.float32)
    assert np.array_equal(f, np.broadcast_to(expected, f.shape))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_finite_at_grazing_and_zero_below_horizon(name):
    eps = np.array([0.0, 1e-12, 1e-7, 1e-4])
    theta = np.concatenate([np.pi / 2 - eps, [0.0, np.pi / 2, 2.0, np.pi]])
    g = np.meshgrid(theta, [0.0, 1.0, np.pi], theta, [0.0, np.pi, 4.0], indexing="ij")
    ti, pi_, to, po = (x.ravel() for x in g)
    for params, _ in EXTREMES[name]:
        brdf = parse_material({"model": name, "params": params})
        for dtype in (np.float64, np.float32):
            f = brdf.evaluate(*(x.astype(dtype) for x in (ti, pi_, to, po)))
            assert f.shape == (ti.size, 3) and f.dtype == np.float32
            assert np.isfinite(f).all()
            assert (f >= 0).all()
            below = (ti.astype(dtype) >= np.pi / 2) | (to.astype(dtype) >= np.pi / 2)
            assert (f[below] == 0).all()


def test_anisotropic_models_depend_on_azimuth_and_isotropic_ones_do_not():
    ti, pi_, to, po = random_dirs(5000, 1.2)
    for spec, aniso in [({"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.5}}, True),
                        ({"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}, False),
                        ({"model": "ward", "params": {"alpha_x": 0.1, "alpha_y": 0.5}}, True),
                        ({"model": "ashikhmin_shirley", "params": {"nu": 10, "nv": 500}}, True),
                        ({"model": "phong", "params": {}}, False)]:
        brdf = parse_material(spec)
        a = brdf.evaluate(ti, pi_, to, po)
        b = brdf.evaluate(ti, pi_ + 0.7, to, po + 0.7)
        assert (not np.allclose(a, b, rtol=1e-3)) == aniso, spec


def test_ggx_normal_incidence_value():
    # wi = wo = n: D = 1/(pi ax ay), G2 = 1, F = f0  ->  f = f0 / (4 pi ax ay)
    brdf = parse_material({"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.4,
                                                      "f0": 0.5}})
    f = brdf.evaluate([0.0], [0.0], [0.0], [0.0])
    np.testing.assert_allclose(f, 0.5 / (4 * np.pi * 0.08), rtol=1e-6)


@njit(cache=True)
def _fast_trig(x, y):
    out = np.empty((3, x.shape[0]))
    for k in range(x.shape[0]):
        out[0, k], out[1, k] = sincos(x[k])
        out[2, k] = atan2(y[k], x[k])
    return out


def test_fast_math_accuracy():
    x = np.concatenate([RNG.uniform(-1e4, 1e4, 100000), [0.0, -0.0, np.pi, -np.pi / 2]])
    y = np.concatenate([RNG.normal(size=100000), [0.0, 1.0, 0.0, -1.0]])
    s, c, a = _fast_trig(x, y)
    assert np.abs(s - np.sin(x)).max() < 1e-12
    assert np.abs(c - np.cos(x)).max() < 1e-12
    assert np.abs(a - np.arctan2(y, x)).max() < 1e-10
