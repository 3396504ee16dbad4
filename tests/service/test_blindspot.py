"""The blind-spot report (brdfdiff.blindspot): cell integrals, seen fractions, reuse, figures."""

import json
import math

import numpy as np
import pytest

from brdfdiff import blindspot as bs
from brdfdiff.blindspot import difference as bs_difference
from brdfdiff.blindspot import domain as bs_domain
from brdfdiff.blindspot import report as bs_report
from brdfdiff.blindspot import write_blindspot_figure
from brdfdiff.brdf import (
    load_brdf,
    parse_material,
    tabulate_microfacet_rgl,
    write_grid,
    write_merl,
    write_utia,
)
from brdfdiff.display import REC709_LUMA
from brdfdiff.precompute.coverage import N_NODES, onion_bins, onion_histogram, to_onion
from brdfdiff.table_store import TableStore

LAMBERT = {"model": "lambert", "params": {"albedo": 0.3}}
CELLS = (N_NODES,) * 4


def ggx(alpha):
    return parse_material({"model": "ggx", "params": {"alpha_x": alpha, "alpha_y": alpha}})


def lambert(albedo):
    return parse_material({"model": "lambert", "params": {"albedo": albedo}})


def luma(rgb):
    return float(np.dot(REC709_LUMA.astype(float), np.broadcast_to(rgb, 3)))


@pytest.fixture(scope="module")
def surface2_store(tmp_path_factory):
    return TableStore(tmp_path_factory.mktemp("tables"))


@pytest.fixture(scope="module")
def surface2_hist(surface2_store):
    return surface2_store.get("surface2", (640, 480)).data["onion_histogram"]


class CellBump:
    """A user BRDF: Lambert albedo 0.3 plus 0.2 1/sr inside the given onion cells."""

    def __init__(self, cells):
        self.flat = np.zeros(N_NODES**4, bool)
        self.flat[np.ravel_multi_index(np.asarray(cells).T, CELLS)] = True

    def evaluate(self, theta_i, phi_i, theta_o, phi_o):
        a_i, b_i = to_onion(np.asarray(theta_i, float), np.asarray(phi_i, float))
        a_o, b_o = to_onion(np.asarray(theta_o, float), np.asarray(phi_o, float))
        flat = np.ravel_multi_index(
            (onion_bins(b_i), onion_bins(a_i), onion_bins(b_o), onion_bins(a_o)), CELLS)
        f = np.full((len(theta_i), 3), 0.3 / np.pi)
        f[self.flat[flat]] += 0.2
        return f


def _pick_cells(hist, seen: bool, k=200, seed=0):
    inner = np.zeros(CELLS, bool)
    inner[2:11, 2:11, 2:11, 2:11] = True  # all four onion angles within +-60 degrees
    cand = np.argwhere(inner & ((hist > 0) == seen))
    assert len(cand) >= k
    return cand[np.random.default_rng(seed).choice(len(cand), k, replace=False)]


@pytest.mark.parametrize("seen, check", [(False, lambda v: v <= 0.02),
                                          (True, lambda v: v >= 0.98)])
def test_bump_in_unseen_or_seen_cells(surface2_hist, seen, check):
    cells = _pick_cells(surface2_hist, seen)
    rep = bs.blind_spot(LAMBERT_BRDF, CellBump(cells), surface2_hist, measure="luminance")
    assert check(rep.visible_fraction), rep.visible_fraction
    default = bs.blind_spot(LAMBERT_BRDF, CellBump(cells), surface2_hist)  # log_luminance
    assert default.measure == bs.DEFAULT_MEASURE == "log_luminance"
    assert check(default.visible_fraction), default.visible_fraction
    # the difference sits exactly in the chosen cells
    mask = np.zeros(CELLS, bool)
    mask[tuple(cells.T)] = True
    assert rep.cell_difference[~mask].max() == 0 and (rep.cell_difference[mask] > 0).all()
    # D_c = 0.2^2 * W_c exactly (constant difference in the cell)
    s = bs.domain_samples(bs.DEFAULT_SAMPLES_PER_AXIS)
    np.testing.assert_allclose(rep.cell_difference[mask],
                               (luma(0.2)) ** 2 * s.cell_weight[mask], rtol=1e-5)
    if not seen:
        fractions = [r["fraction"] for r in rep.unseen_regions]
        assert len(fractions) == 3 and fractions == sorted(fractions, reverse=True)
        assert fractions[0] > 0.05 and sum(fractions) <= 1 + 1e-6
        assert rep.seen_error == 0.0


LAMBERT_BRDF = lambert(0.3)


def test_identical_brdfs(surface2_hist):
    rep = bs.blind_spot(ggx(0.2), ggx(0.2), surface2_hist)
    assert rep.domain_error == 0.0 and rep.seen_error == 0.0
    assert rep.visible_fraction is None and "do not differ" in rep.reason
    doc = rep.to_json()
    assert set(doc) == {"visible_fraction", "domain_error", "seen_error", "unseen_regions",
                        "measure", "samples_per_cell", "domain", "reason"}
    json.dumps(doc)
    assert bs.domain_error(LAMBERT_BRDF, lambert(0.3), measure="log_luminance") == 0.0


def test_json_fields_when_different(surface2_hist):
    doc = bs.blind_spot(ggx(0.2), ggx(0.3), surface2_hist).to_json()
    assert set(doc) == {"visible_fraction", "domain_error", "seen_error", "unseen_regions",
                        "measure", "samples_per_cell", "domain"}
    assert doc["samples_per_cell"] == bs.DEFAULT_SAMPLES_PER_AXIS**4
    region = doc["unseen_regions"][0]
    assert set(region) == {"description", "theta_max_deg", "theta_h_deg", "fraction"}
    assert "% of the difference" in region["description"]
    json.dumps(doc, allow_nan=False)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_cosine_weights_integrate_to_pi_squared(n):
    s = bs.domain_samples(n)
    assert s.size == 28561 * n**4
    assert math.isclose(s.cell_weight.sum(), math.pi**2, rel_tol=1e-12)
    assert math.isclose(float(s.weight.sum(dtype=np.float64)), math.pi**2, rel_tol=1e-6)
    assert (s.theta_i < np.pi / 2).all() and (s.theta_o < np.pi / 2).all()
    assert bs.domain_samples(n) is s  # cached


@pytest.mark.parametrize("a, b", [(0.3, 0.5), (0.9, 0.0), ([0.5, 0.4, 0.3], 0.2)])
def test_lambert_closed_form(a, b):
    expected = abs(luma(a) - luma(b)) / np.pi
    for n in (1, 2):
        assert math.isclose(bs.domain_error(lambert(a), lambert(b), n, "luminance"), expected,
                            rel_tol=1e-5)
    eps = bs.LOG_EPSILON
    log_expected = abs(math.log(eps + luma(a) / np.pi) - math.log(eps + luma(b) / np.pi))
    assert math.isclose(bs.domain_error(lambert(a), lambert(b), measure="log_luminance"),
                        log_expected, rel_tol=1e-5)


@pytest.mark.parametrize("a, b, n", [
    (0.2, 0.3, bs.DEFAULT_SAMPLES_PER_AXIS),  # the default density, a GGX pair
    (0.05, 0.08, 2),  # a specular pair converges from n = 2 (3 % from n = 1)
])
def test_log_luminance_converges_for_ggx(a, b, n):
    """Doubling the density per axis changes domain_error by < 2 %."""
    try:
        e1 = bs.domain_error(ggx(a), ggx(b), n, "log_luminance")
        e2 = bs.domain_error(ggx(a), ggx(b), 2 * n, "log_luminance")
        assert abs(e2 - e1) / e2 < 0.02, (a, b, e1, e2)
    finally:
        bs.clear_cache()  # the n = 4 samples hold about 160 MB


def test_luminance_is_dominated_by_grazing_mirror_configurations():
    """The GGX value grows like 1/cos at grazing mirror pairs (height-correlated Smith), so
    most of the luminance difference of a GGX pair lies at max(theta) > 75 deg, theta_h < 5."""
    d = bs.domain_difference(ggx(0.2), ggx(0.3), measure="luminance")
    bands = d.band_difference.sum(axis=0, dtype=np.float64) / d.total
    assert bands[5 * 7 + 0] > 0.7


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("measured")
    base = ggx(0.3)
    write_merl(tmp / "m.binary", base)
    write_utia(tmp / "u.bin", base)
    write_grid(tmp / "g.h5", base)
    tabulate_microfacet_rgl(tmp / "r.bsdf", base, 0.3, 0.3)
    return {name: load_brdf(tmp / name) for name in ("m.binary", "u.bin", "g.h5", "r.bsdf")}


@pytest.mark.parametrize("name", ["m.binary", "u.bin", "g.h5", "r.bsdf"])
def test_measured_files(measured, surface2_hist, name):
    brdf = measured[name]
    base = ggx(0.3)
    real = bs.domain_error(base, ggx(0.4), measure="log_luminance")
    err = bs.domain_error(base, brdf, measure="log_luminance")
    assert 0 < err < 0.5 * real, (err, real)
    rep = bs.blind_spot(brdf, brdf, surface2_hist)
    assert rep.domain_error == 0.0 and rep.visible_fraction is None
    rep = bs.blind_spot(brdf, base, surface2_hist)
    assert 0.0 <= rep.visible_fraction <= 1.0 and math.isfinite(rep.domain_error)


def test_stack_uses_union_of_views(surface2_hist):
    rng = np.random.default_rng(1)
    k = 5000
    other = onion_histogram(rng.uniform(0, 1.4, k), rng.uniform(0, 6.28, k),
                            rng.uniform(0, 1.4, k), rng.uniform(0, 6.28, k))
    views = [surface2_hist, other]
    union = bs.seen_cells(views)
    assert union.shape == CELLS and union.dtype == bool
    for v in views:
        assert (union >= bs.seen_cells(v)).all()
    assert (union == ((surface2_hist + other) > 0)).all()
    assert (bs.seen_cells(np.stack(views)) == union).all()
    assert union.sum() > bs.seen_cells(surface2_hist).sum()
    diff = bs.domain_difference(ggx(0.2), ggx(0.3), measure="log_luminance")
    both = diff.report(views).visible_fraction
    assert both >= max(diff.report(v).visible_fraction for v in views)


def test_reference_side_reuse(surface2_hist):
    side = bs.DomainReference.from_brdf(ggx(0.2), 2, "luminance")
    fresh = bs.blind_spot(ggx(0.2), ggx(0.3), surface2_hist, 2, measure="luminance")
    reused = bs.blind_spot(None, ggx(0.3), surface2_hist, 2, reference_side=side,
                           measure="luminance")
    assert reused.to_json() == fresh.to_json()
    with pytest.raises(ValueError, match="reference_side"):
        bs.domain_difference(None, ggx(0.3), 1, reference_side=side)
    assert bs.DomainReference.key_for(ggx(0.2)) is not None
    assert bs.DomainReference.key_for(CellBump(np.zeros((1, 4), int))) is None
    # one DomainDifference serves several surfaces
    diff = bs.domain_difference(ggx(0.2), ggx(0.3), 2, measure="luminance")
    assert diff.report(surface2_hist).to_json() == fresh.to_json()


def test_functions_and_bad_input(surface2_hist):
    def const(ti, pi, to, po):
        return np.full((len(ti), 3), 0.3 / np.pi)

    assert bs.domain_error(LAMBERT_BRDF, const) < 1e-7
    with pytest.raises(ValueError, match="measure"):
        bs.domain_error(LAMBERT_BRDF, const, measure="rgb")
    with pytest.raises(ValueError, match="samples_per_axis"):
        bs.domain_error(LAMBERT_BRDF, const, 0)
    with pytest.raises(ValueError, match="onion_histogram"):
        bs.seen_cells(np.ones((13, 13)))
    with pytest.raises(ValueError, match="test"):
        bs.domain_error(LAMBERT_BRDF, lambda ti, pi, to, po: np.zeros((len(ti), 2)))
    with pytest.raises(ValueError, match="non-finite"):
        bs.domain_error(LAMBERT_BRDF, lambda ti, pi, to, po: np.full((len(ti), 3), np.nan))


def test_image_and_figure(surface2_hist, tmp_path):
    cells = _pick_cells(surface2_hist, False, k=20)
    rep = bs.blind_spot(LAMBERT_BRDF, CellBump(cells), surface2_hist)
    img = bs.blindspot_image(rep)
    assert img.shape == (169, 169, 3) and img.dtype == np.uint8
    lit = img.max(axis=-1) > 0
    assert lit.sum() == 20  # one pixel per cell with a difference
    assert (img[lit][:, 0] > img[lit][:, 2]).all()  # unseen cells: orange
    out = write_blindspot_figure(rep, tmp_path / "bs.png", title="test")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*tmp"))


@pytest.mark.parametrize("seen", [False, True])
def test_every_compare_reports_what_the_image_metrics_miss(surface2_store, surface2_hist, seen):
    """Through the public Python API, with a user BRDF: a difference hidden in 200 cells that
    surface2 does not see passes every image metric, and the report says so."""
    import brdfdiff

    bump = CellBump(_pick_cells(surface2_hist, seen))
    r = brdfdiff.compare(LAMBERT, bump, surfaces=["surface2"], resolution=(640, 480),
                         metrics=["rmse", "delta_e2000", "ssim"], tables=surface2_store)
    s = r.surfaces["surface2"]
    doc = r.to_json()["surfaces"]["surface2"]["blind_spot"]
    assert doc["visible_fraction"] == s.blind_spot.visible_fraction
    if seen:
        assert doc["visible_fraction"] >= 0.98
        assert s.metrics["rmse"] > 0
    else:
        assert doc["visible_fraction"] <= 0.02
        assert s.metrics["rmse"] == 0 and s.metrics["delta_e2000"] == 0
        assert s.metrics["ssim"] == pytest.approx(1.0)
    assert r.reproducibility["blind_spot"]["measure"] == "log_luminance"


def test_domain_error_is_a_registry_metric(surface2_store):
    """``domain_error`` is in the metric registry: through compare it equals the blind-spot
    report's; from images alone it cannot be computed, and says why."""
    import brdfdiff
    from brdfdiff.metrics import METRICS, MetricContext, compute_metrics

    assert METRICS["domain_error"].input == "brdf"
    r = brdfdiff.compare(ggx(0.2), ggx(0.3), surfaces=["surface2"], resolution=(160, 120),
                         metrics=["rmse", "domain_error"], tables=surface2_store)
    s = r.surfaces["surface2"]
    assert s.metrics["domain_error"] == s.blind_spot.domain_error > 0
    off = brdfdiff.compare(ggx(0.2), ggx(0.3), surfaces=["surface2"], resolution=(160, 120),
                           metrics=["domain_error"], tables=surface2_store, blind_spot=False)
    assert off.surfaces["surface2"].metrics["domain_error"] == s.metrics["domain_error"]
    assert off.surfaces["surface2"].blind_spot is None
    img = np.ones((8, 8, 3), np.float32)
    with pytest.raises(ValueError, match="domain_error needs the two BRDFs"):
        compute_metrics(MetricContext(img, img, None), ["domain_error"])


# ------------------------------------------------------------------ the isotropic domain
def aniso_ggx(ax, ay):
    return parse_material({"model": "ggx", "params": {"alpha_x": ax, "alpha_y": ay}})


def ggx_f0(alpha):
    return parse_material({"model": "ggx", "params": {"alpha_x": alpha, "alpha_y": alpha,
                                                      "f0": 1.0}})


@pytest.fixture(scope="module")
def surface2_iso(surface2_store):
    return surface2_store.get("surface2", (640, 480)).data["iso_histogram"]


@pytest.mark.parametrize("n", [1, 2, 3])
def test_isotropic_weights_integrate_to_pi_squared(n):
    s = bs.domain_samples(n, "isotropic")
    assert s.size == 13**3 * n**3 and s.domain == "isotropic" and s.samples_per_cell == n**3
    assert math.isclose(s.cell_weight.sum(), math.pi**2, rel_tol=1e-12)
    assert math.isclose(float(s.weight.sum(dtype=np.float64)), math.pi**2, rel_tol=1e-6)
    assert (s.phi_i == 0).all() and (0 <= s.phi_o).all() and (s.phi_o <= np.pi).all()
    assert bs.domain_samples(n, "isotropic") is s


@pytest.mark.parametrize("a, b", [(0.3, 0.5), ([0.5, 0.4, 0.3], 0.2)])
def test_isotropic_lambert_closed_form(a, b):
    expected = abs(luma(a) - luma(b)) / np.pi
    got = bs.domain_error(lambert(a), lambert(b), 1, measure="luminance", domain="isotropic")
    assert got == pytest.approx(expected, rel=1e-6)


def test_isotropic_cells_fold_by_reciprocity(surface2_iso):
    diff = bs.domain_difference(ggx(0.2), ggx(0.3), domain="isotropic")
    lo, hi = np.tril_indices(13, -1)  # theta_lo > theta_hi: no such cell
    assert diff.cell_difference.shape == (13, 13, 13)
    assert (diff.cell_difference[lo, hi] == 0).all() and (diff.cell_weight[lo, hi] == 0).all()
    assert np.count_nonzero(diff.cell_weight) == 1183
    assert math.isclose(diff.cell_weight.sum(), math.pi**2, rel_tol=1e-12)
    rep = diff.report(surface2_iso)
    assert rep.domain == "isotropic" and rep.to_json()["domain"] == "isotropic"
    assert rep.seen.shape == (13, 13, 13)
    assert (rep.seen == (surface2_iso > 0)).all()
    with pytest.raises(ValueError, match="iso_histogram"):
        diff.report(np.ones((13, 13)))


def test_isotropic_domain_error_agrees_with_4d():
    """For an isotropic pair both domains integrate the same function: the figures converge
    to the same value (n = 4 on each)."""
    a, b = ggx_f0(0.2), ggx_f0(0.3)
    four = bs.domain_error(a, b, 4)
    iso = bs.domain_error(a, b, 4, domain="isotropic")
    assert iso == pytest.approx(four, rel=1e-3)
    assert bs.domain_error(a, b, 1, domain="isotropic") == pytest.approx(four, rel=0.01)


def test_isotropic_report_against_monte_carlo(surface2_iso):
    """An independent estimate: random direction pairs over the whole 4D domain (cosine-
    weighted, arbitrary azimuths), each counted in its isotropic cell by the coverage module's
    own binning; the seen share and the distance match the quadrature's."""
    from brdfdiff.precompute.coverage import iso_bins

    rng = np.random.default_rng(7)
    k = 400_000

    def cosine_directions():
        u = rng.random(k)
        return np.arcsin(np.sqrt(u)), rng.uniform(0, 2 * np.pi, k)  # pdf cos(theta) / pi

    ti, pi_ = cosine_directions()
    to, po = cosine_directions()
    a, b = ggx_f0(0.2), ggx_f0(0.3)
    ya = np.log(bs.LOG_EPSILON + np.asarray(a.evaluate(ti, pi_, to, po), float) @ REC709_LUMA)
    yb = np.log(bs.LOG_EPSILON + np.asarray(b.evaluate(ti, pi_, to, po), float) @ REC709_LUMA)
    d2 = (ya - yb) ** 2
    seen = (surface2_iso > 0).reshape(-1)[iso_bins(ti, pi_, to, po)]
    mc_visible = d2[seen].sum() / d2.sum()
    rep = bs.blind_spot(a, b, surface2_iso, 3, domain="isotropic")
    assert rep.visible_fraction == pytest.approx(mc_visible, abs=0.01)
    assert rep.domain_error == pytest.approx(math.sqrt(d2.mean()), rel=0.01)


def test_ggx_pair_on_surface2_counts_its_own_domain(surface2_store):
    """The issue's pair: GGX alpha 0.2 against 0.3 (f0 1) on surface2 at 640x480."""
    import brdfdiff

    a = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2, "f0": 1.0}}
    b = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3, "f0": 1.0}}
    kw = dict(surfaces=["surface2"], resolution=(640, 480), metrics=["rmse"],
              tables=surface2_store)
    auto = brdfdiff.compare(a, b, **kw)
    doc = auto.to_json()["surfaces"]["surface2"]["blind_spot"]
    assert doc["domain"] == "isotropic"
    assert 0.55 <= doc["visible_fraction"] <= 0.65
    record = auto.reproducibility["blind_spot"]
    assert record["domain"] == "isotropic" and record["isotropy"]["pair_isotropic"] is True
    assert record["isotropy"]["reference"] == {"name": "ggx", "isotropic": True,
                                               "basis": "parameters"}
    four = brdfdiff.compare(a, b, blind_spot_domain="4d", **kw)
    b4 = four.to_json()["surfaces"]["surface2"]["blind_spot"]
    assert b4["domain"] == "4d" and b4["visible_fraction"] == pytest.approx(0.455, abs=0.005)
    assert four.surfaces["surface2"].metrics == auto.surfaces["surface2"].metrics
    with pytest.raises(ValueError, match="blind_spot_domain"):
        brdfdiff.compare(a, b, blind_spot_domain="3d", **kw)


def test_anisotropic_or_unknown_side_keeps_4d():
    iso, aniso = ggx(0.2), aniso_ggx(0.1, 0.3)
    assert bs.pair_domain(iso, aniso)[0] == "4d"
    domain, record = bs.pair_domain(iso, aniso)
    assert record["pair_isotropic"] is False and record["test"]["isotropic"] is False

    def plain(ti, pi, to, po):
        return np.full((len(ti), 3), 0.1)

    domain, record = bs.pair_domain(iso, plain)  # a bare function: unknown
    assert domain == "4d" and record["pair_isotropic"] is None
    assert bs.pair_domain(iso, aniso, "isotropic")[0] == "isotropic"  # as asked
    assert bs.pair_domain(iso, iso)[0] == "isotropic"


class IsoCellBump:
    """A user BRDF: Lambert albedo 0.3, times 1.5 inside the given isotropic cells (folded
    [theta_lo, theta_hi, dphi]); isotropic and reciprocal by construction."""

    isotropic = True

    def __init__(self, cells):
        self.cells = np.asarray(cells, bool).reshape(-1)

    def evaluate(self, theta_i, phi_i, theta_o, phi_o):
        from brdfdiff.precompute.coverage import iso_bins

        f = np.full((len(theta_i), 3), 0.3 / np.pi)
        f[self.cells[iso_bins(theta_i, phi_i, theta_o, phi_o)]] *= 1.5
        return f


def test_difference_in_unseen_isotropic_cells_is_reported_hidden(surface2_store, surface2_iso):
    """A pair that differs only in isotropic cells surface2 never sees: the images are
    identical (every metric reads 0) and the report says the difference is hidden."""
    import brdfdiff

    unseen = np.zeros((13, 13, 13), bool)
    lo, hi, dp = np.nonzero(surface2_iso == 0)
    keep = lo <= hi
    unseen[lo[keep], hi[keep], dp[keep]] = True
    test = brdfdiff.api.UserBRDF(IsoCellBump(unseen).evaluate, name="bump", isotropic=True)
    r = brdfdiff.compare(LAMBERT, test, surfaces=["surface2"], resolution=(640, 480),
                         metrics=["rmse", "delta_e2000", "ssim"], tables=surface2_store)
    s = r.surfaces["surface2"]
    assert s.blind_spot.domain == "isotropic"
    assert s.blind_spot.visible_fraction <= 0.02
    assert s.metrics["rmse"] == 0 and s.metrics["delta_e2000"] == 0
    assert s.metrics["ssim"] == pytest.approx(1.0)
    # on the 4D domain the same pair looks partly visible: cells rotated into view count
    four = brdfdiff.compare(LAMBERT, test, surfaces=["surface2"], resolution=(640, 480),
                            metrics=["rmse"], tables=surface2_store, blind_spot_domain="4d")
    assert four.surfaces["surface2"].blind_spot.visible_fraction > 0.02


@pytest.fixture(scope="module")
def waves_fields():
    """The waves recipe with its swirl tangent field and the same geometry with the radial
    field, at 160x120."""
    from dataclasses import replace

    from brdfdiff.precompute.build import build_table
    from brdfdiff.precompute.recipes import shipped_recipes

    swirl = shipped_recipes()["waves"].with_size(160, 120)
    assert swirl.tangent_field == "swirl"
    radial = replace(swirl, tangent_field="radial")
    return build_table(swirl), build_table(radial)


def test_tangent_field_cannot_change_an_isotropic_report(waves_fields):
    swirl, radial = waves_fields
    iso = bs.domain_difference(ggx(0.2), ggx(0.3), domain="isotropic")
    v_swirl = iso.report(swirl.iso_histogram).visible_fraction
    v_radial = iso.report(radial.iso_histogram).visible_fraction
    assert v_swirl == pytest.approx(v_radial, abs=1e-9)
    # an anisotropic pair on the 4D domain: the field decides which cells are seen
    four = bs.domain_difference(aniso_ggx(0.1, 0.4), aniso_ggx(0.2, 0.4))
    a_swirl = four.report(swirl.onion_histogram).visible_fraction
    a_radial = four.report(radial.onion_histogram).visible_fraction
    assert abs(a_swirl - a_radial) > 1e-3


def test_isotropic_image_and_figure(surface2_iso, tmp_path):
    rep = bs.blind_spot(ggx(0.2), ggx(0.3), surface2_iso, domain="isotropic")
    img = bs.blindspot_image(rep)
    assert img.shape == (13, 169, 3) and img.dtype == np.uint8
    out = write_blindspot_figure(rep, tmp_path / "iso.png", title="iso")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_isotropic_stack_is_the_union_of_views(surface2_iso):
    rng = np.random.default_rng(3)
    from brdfdiff.precompute.coverage import iso_histogram

    k = 3000
    other = iso_histogram(rng.uniform(0, 1.5, k), rng.uniform(0, 6.28, k),
                          rng.uniform(0, 1.5, k), rng.uniform(0, 6.28, k))
    union = bs.seen_cells([surface2_iso, other], "isotropic")
    assert (union == ((surface2_iso + other) > 0)).all()
    diff = bs.domain_difference(ggx(0.2), ggx(0.3), domain="isotropic")
    assert diff.report([surface2_iso, other]).visible_fraction >= \
        diff.report(surface2_iso).visible_fraction


def test_a_theta_h_band_edge_belongs_to_the_band_above():
    # w_i = w_o at theta 30 deg: theta_h is 30 deg exactly (up to the last bits), an edge
    from brdfdiff.blindspot.domain import THETA_H_BANDS_DEG, _band

    t = np.radians(30.0)
    above = THETA_H_BANDS_DEG.index(30.0)  # the band [30, 45)
    n_h = len(THETA_H_BANDS_DEG) - 1
    assert int(_band(t, 0.0, t, 0.0)) % n_h == above
    assert int(_band(t - 1e-6, 0.0, t - 1e-6, 0.0)) % n_h == above - 1
    for nudge in (-1e-12, 1e-12):  # a few ulp either way: the same band
        assert int(_band(t + nudge, 0.0, t + nudge, 0.0)) % n_h == above


def test_unseen_band_sum_is_numpys_sum_of_the_unseen_rows():
    """The report's band sums (a compiled loop, no copy of the rows) equal numpy's float64 sum
    of the selected rows bit for bit, for any mask, including none and all rows."""
    rng = np.random.default_rng(7)
    for cells in (bs_domain._N_CELLS, 2197, 3, 0):
        rows = rng.random((cells, bs_domain.N_BANDS), dtype=np.float32)
        rows *= rng.choice(np.float32([0.0, 1e-6, 1.0, 1e4]), size=rows.shape)
        for p in (0.0, 0.2, 0.85, 1.0):
            unseen = rng.random(cells) < p
            want = rows[unseen].sum(axis=0, dtype=np.float64)
            got = bs_report._unseen_band_sum(rows, unseen)
            assert got.dtype == np.float64 and np.array_equal(got, want), (cells, p)


def test_small_sample_sets_run_on_the_calling_thread_and_keep_its_thread_count():
    """A small sample set is evaluated with numba held to one thread (the values are those of
    every thread, the caller's thread count is restored, also after an error); a large one
    keeps every thread."""
    import numba

    seen_threads = []

    def brdf(ti, pi_, to, po):
        seen_threads.append(numba.get_num_threads())
        if len(seen_threads) == 3:
            raise RuntimeError("boom")
        return np.full((len(ti), 3), 0.1, np.float32)

    before = numba.get_num_threads()
    s = bs.domain_samples(1)
    assert s.size <= bs_difference._ONE_THREAD_SAMPLES
    assert np.array_equal(bs_difference._planar(brdf, s, "test"),
                          np.full((3, s.size), 0.1, np.float32))
    assert seen_threads == [1] and numba.get_num_threads() == before
    big = bs_domain._build_samples(3, [6])  # 2,197 x 81 samples of one beta_i bin
    assert big.size > bs_difference._ONE_THREAD_SAMPLES
    bs_difference._planar(brdf, big, "test")
    assert seen_threads[1] == before
    with pytest.raises(RuntimeError, match="boom"):
        bs_difference._planar(brdf, s, "test")
    assert numba.get_num_threads() == before
    # a GGX pair: the same values and the same report with one thread or every thread
    ref, test = parse_material({"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.35}}), \
        parse_material({"model": "ggx", "params": {"alpha_x": 0.25, "alpha_y": 0.3}})
    one = bs.domain_difference(ref, test)
    keep = bs_difference._ONE_THREAD_SAMPLES
    try:
        bs_difference._ONE_THREAD_SAMPLES = 0
        every = bs.domain_difference(ref, test)
    finally:
        bs_difference._ONE_THREAD_SAMPLES = keep
    assert np.array_equal(one.cell_difference, every.cell_difference)
    assert np.array_equal(one.band_difference, every.band_difference)
