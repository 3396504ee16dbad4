import math

import numpy as np
import pytest

from brdfdiff.precompute.surfaces import (
    HS_RADIUS,
    SURFACES,
    evaluate_surface,
    resolve_surface_params,
)


def _points(name, n=4000, seed=0):
    rng = np.random.default_rng(seed)
    limit = {"sphere": 0.19, "blob": 0.15}.get(name, 0.97)
    r = np.sqrt(rng.uniform(0.0004, 1.0, n)) * limit
    phi = rng.uniform(0, 2 * np.pi, n)
    r = r[(r > 0.02)]
    phi = phi[: r.size]
    # Stay away from the kinks of the Appendix helpers (HS rim at k, fillet end at 2k, m2 cut).
    far = np.ones_like(r, bool)
    for kink in (HS_RADIUS, 2 * HS_RADIUS, 0.047, 1.5 * HS_RADIUS):
        far &= np.abs(r - kink) > 0.004
    return r[far] * np.cos(phi[far]), r[far] * np.sin(phi[far])


@pytest.mark.parametrize("name", list(SURFACES))
def test_analytic_gradient_matches_central_differences(name):
    x, y = _points(name)
    z, zx, zy = evaluate_surface(name, None, x, y)
    h = 1e-6
    fxp, _, _ = evaluate_surface(name, None, x + h, y)
    fxm, _, _ = evaluate_surface(name, None, x - h, y)
    fyp, _, _ = evaluate_surface(name, None, x, y + h)
    fym, _, _ = evaluate_surface(name, None, x, y - h)
    ok = np.isfinite(fxp + fxm + fyp + fym + z)
    assert ok.mean() > 0.95
    num_x = (fxp - fxm) / (2 * h)
    num_y = (fyp - fym) / (2 * h)
    scale = 1 + np.abs(zx[ok]) + np.abs(zy[ok])
    assert np.max(np.abs(num_x[ok] - zx[ok]) / scale) < 1e-5
    assert np.max(np.abs(num_y[ok] - zy[ok]) / scale) < 1e-5


def test_surface1_closed_form_at_a_point():
    # Eq. 1 evaluated by hand: s sin(na phi)(r + 1) cos(nr pi r) + sqrt(R^2 - r^2) - R.
    s, nr, na, R = 0.06, 8.0, 5.0, 4.3
    r, phi = 0.37, 1.1
    expected = s * np.sin(na * phi) * (r + 1) * np.cos(nr * np.pi * r) + np.sqrt(R**2 - r**2) - R
    z, _, _ = evaluate_surface("surface1", {"s": s, "nr": nr, "na": na, "R": R},
                               r * np.cos(phi), r * np.sin(phi))
    assert z == pytest.approx(expected, abs=1e-12)


def test_surface2_central_hemisphere_reading():
    # HS outside the s[...] bracket (default): the centre is a hemisphere of radius k = 0.09 m
    # on top of the protruding sphere term (0 at r = 0).
    z, _, _ = evaluate_surface("surface2", None, 0.0, 0.0)
    assert z == pytest.approx(HS_RADIUS, abs=1e-12)
    z_lit, _, _ = evaluate_surface("surface2", {"hs_scaled": 1.0}, 0.0, 0.0)
    assert z_lit == pytest.approx(0.091 * HS_RADIUS, abs=1e-12)


def test_outside_domain_is_nan():
    z, _, _ = evaluate_surface("surface1", None, 1.2, 0.0)
    assert np.isnan(z)
    z, _, _ = evaluate_surface("sphere", {"rho": 0.2}, 0.25, 0.0)
    assert np.isnan(z)


@pytest.mark.parametrize(
    "name,params,field",
    [("surface1", {"s": 0.5}, "s"), ("surface1", {"nr": 1.0}, "nr"),
     ("surface2", {"R": 20.0}, "R"), ("surface3", {"bogus": 1}, "bogus"),
     ("surface1", {"s": float("nan")}, "s")],
)
def test_parameter_ranges_are_enforced(name, params, field):
    with pytest.raises(ValueError, match=field):
        resolve_surface_params(name, params)


def test_published_parameters_are_inside_the_ranges():
    published = {
        "surface1": {"s": 0.060, "nr": 8.0, "na": 5.0, "R": 4.3},
        "surface2": {"s": 0.091, "nr": 14.5, "na": 6.0, "R": 5.2},
        "surface3": {"s": 0.047, "nr": 15.0, "na": 9.0, "R": 1.9},
    }
    for name, params in published.items():
        resolve_surface_params(name, params)


# ------------------------------------------------------ the Appendix formulas, independently
def _appendix_hs(r, c=None):
    """HS(r, c) of the Appendix; its body uses only the fixed k = 0.09 m, not c."""
    k = 0.09
    if r < k:
        return math.sqrt(k * k - r * r)
    if r < 2 * k:
        return -math.sqrt(k * k - (2 * k - r) ** 2)
    return -k


def _appendix_tx(x, t1, t2):
    v = min(max((x - t1) / (t2 - t1), 0.0), 1.0)
    return v ** 3 * (v * (6 * v - 15) + 10)


def _appendix_s2(r, phi, s, nr, na, R):
    """Eq. (3) with HS outside the s[...] bracket (the default reading, hs_scaled = 0)."""
    k = 0.09
    t1, t2 = 1.0 * k, 1.5 * k
    m1 = ((r - t1) * nr + 0.25) * math.pi if r >= t1 else 0.0
    tx = _appendix_tx(r, t1, t2)
    return (s * tx * math.sin(na * 2 * phi) * math.cos(m1) + _appendix_hs(r) * (1.0 - tx)
            + math.sqrt(R * R - r * r) - R)


def _appendix_s3(r, phi, s, nr, na, R):
    """Eq. (4) with m2(r, s) = 0 for r <= s, else r (the literal reading)."""
    m2 = 0.0 if r <= s else r
    return (s * (10 * m2 * m2 * math.sin(na * phi + math.sin(nr * math.pi * m2))
                 + math.sqrt(R * R - m2 * m2)) + _appendix_hs(r, 0.25))


@pytest.mark.parametrize("name, formula, params", [
    ("surface2", _appendix_s2, {"s": 0.091, "nr": 14.5, "na": 6.0, "R": 5.2}),
    ("surface3", _appendix_s3, {"s": 0.047, "nr": 15.0, "na": 9.0, "R": 1.9}),
])
def test_surface_matches_the_appendix_formula(name, formula, params):
    """Heights at chosen points (the hemisphere, its fillet, both transitions, the outer
    surface, several azimuths) equal Eq. (3)/(4) evaluated in plain Python."""
    radii = [0.0, 0.03, 0.0899, 0.09, 0.1, 0.12, 0.135, 0.15, 0.179, 0.2, 0.35, 0.6, 0.8]
    phis = [0.0, 0.4, 1.3, math.pi, 4.0, 6.1]
    pts = [(r, ph) for r in radii for ph in phis]
    x = np.array([r * math.cos(ph) for r, ph in pts])
    y = np.array([r * math.sin(ph) for r, ph in pts])
    z, _, _ = evaluate_surface(name, params, x, y)
    expected = np.array([formula(r, ph, **params) for r, ph in pts])
    # 1e-8 m: r = 0.0899 sits where sqrt(k^2 - r^2) amplifies the rounding of r = |(x, y)|
    np.testing.assert_allclose(z, expected, rtol=0, atol=1e-8)


# ------------------------------------------------------------------ the waves family
def _waves_formula(x, y, s, nu, m, R, hs):
    """The waves family written out in plain Python (docstring of brdfdiff.precompute.surfaces):
    f = T(r) s/sqrt(m) sum_j cos(2 pi nu (x cos(pi j/m) + y sin(pi j/m)))
        + hs HS(r) (1 - T(r)) + sqrt(R^2 - r^2) - R,  T = TX(r, k, 1.5 k)."""
    k = 0.09
    r = math.hypot(x, y)
    w = sum(math.cos(2 * math.pi * nu * (x * math.cos(math.pi * j / m)
                                         + y * math.sin(math.pi * j / m)))
            for j in range(int(m))) * s / math.sqrt(m)
    t = _appendix_tx(r, k, 1.5 * k)
    return t * w + hs * _appendix_hs(r) * (1 - t) + math.sqrt(R * R - r * r) - R


@pytest.mark.parametrize("params", [
    {"s": 0.02, "nu": 15.6, "m": 5.0, "R": 6.1, "hs": 0.95},
    {"s": 0.004, "nu": 55.0, "m": 2.0, "R": 1.0, "hs": 0.0},
    {"s": 0.05, "nu": 2.0, "m": 7.0, "R": 12.0, "hs": 1.0},
])
def test_waves_match_their_formula(params):
    rng = np.random.default_rng(4)
    r = np.concatenate([[0.0, 0.05, 0.0899, 0.1, 0.12, 0.135, 0.2], rng.uniform(0, 0.99, 40)])
    phi = rng.uniform(0, 2 * np.pi, r.size)
    x, y = r * np.cos(phi), r * np.sin(phi)
    z, _, _ = evaluate_surface("waves", params, x, y)
    expected = [_waves_formula(a, b, **params) for a, b in zip(x, y, strict=True)]
    np.testing.assert_allclose(z, expected, rtol=0, atol=1e-9)


def test_waves_cell_bounds_hold_between_samples():
    """The renderer's safe steps rest on the cell bounds: dense samples of f and |grad f|
    inside every cell stay within [zmin, zmax] and below G (the analytic widening)."""
    from brdfdiff.precompute.bounds import cell_bounds
    from brdfdiff.precompute.surfaces import SURFACES

    params = {"s": 0.03, "nu": 60.0, "m": 3.0, "R": 2.0, "hs": 0.0}
    _, packed = resolve_surface_params("waves", params)
    n = 32
    zmin, zmax, gmax, _ = cell_bounds(SURFACES["waves"].kind, packed, 1.0, n)
    h = 2.0 / n
    fine = (np.arange(17) + 0.5) / 17
    for ix, iy in [(16, 16), (20, 9), (5, 14), (16, 2), (25, 25)]:
        xs = -1 + (ix + fine) * h
        ys = -1 + (iy + fine) * h
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        z, zx, zy = evaluate_surface("waves", params, X, Y)
        ok = np.isfinite(z)
        assert ok.any()
        assert zmin[ix, iy] <= z[ok].min() and z[ok].max() <= zmax[ix, iy]
        assert np.hypot(zx, zy)[ok].max() <= gmax[ix, iy]
