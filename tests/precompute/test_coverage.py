import numpy as np
import pytest

from brdfdiff.precompute.build import table_statistics
from brdfdiff.precompute.coverage import (
    N_NODES,
    coverage_4d,
    dark_fraction,
    from_onion,
    half_diff_histogram,
    onion_bins,
    onion_bins_xyz,
    onion_histogram,
    onion_index,
    to_onion,
)
from brdfdiff.precompute.frames import angles_to_local, half_diff_angles


def test_onion_round_trip():
    rng = np.random.default_rng(0)
    theta = np.arccos(rng.uniform(0.0001, 1, 100000))
    phi = rng.uniform(0, 2 * np.pi, 100000)
    alpha, beta = to_onion(theta, phi)
    assert np.all(np.abs(alpha) <= np.pi / 2) and np.all(np.abs(beta) <= np.pi / 2)
    theta2, phi2 = from_onion(alpha, beta)
    v1 = angles_to_local(theta, phi)
    v2 = angles_to_local(theta2, phi2)
    assert np.max(np.abs(v1 - v2)) < 1e-12


def test_onion_definition_closed_form():
    # Normal direction -> (0, 0); tangent +x at the horizon -> beta = 90 deg.
    a, b = to_onion(np.array([0.0, np.pi / 2]), np.array([0.0, 0.0]))
    assert np.allclose(np.degrees(b), [0, 90]) and np.allclose(np.degrees(a), [0, 0])
    # y axis at the horizon -> alpha = 90, beta = 0.
    a, b = to_onion(np.array([np.pi / 2]), np.array([np.pi / 2]))
    assert np.degrees(a[0]) == pytest.approx(90) and abs(b[0]) < 1e-12


def test_bins_are_centred_on_15_degree_nodes():
    deg = np.array([-90, -82.6, -82.4, -7.4, 0, 7.4, 7.6, 82.6, 90])
    assert onion_bins(np.radians(deg)).tolist() == [0, 0, 1, 6, 6, 6, 7, 12, 12]
    assert N_NODES == 13


def test_ties_follow_one_rule_in_the_renderer_and_the_reference():
    # every bin edge (-82.5, -67.5, ..., 82.5 degrees) is a tie; the rule sends it up
    edges = -82.5 + 15.0 * np.arange(12)
    assert [onion_index(e) for e in edges] == list(range(1, 13))
    # the array path (coverage.onion_bins) on radians that are exactly those degrees, the
    # renderer's path (onion_bins_xyz) on unit vectors: both by onion_index
    exact = [e for e in edges if np.degrees(np.radians(e)) == e]
    assert len(exact) >= 6
    assert onion_bins(np.radians(exact)).tolist() == [onion_index(e) for e in exact]
    for k, edge in enumerate(edges):  # either side of each edge, on both axes
        for deg, want in ((edge - 1e-7, k), (edge + 1e-7, k + 1)):
            x, z = np.sin(np.radians(deg)), np.cos(np.radians(deg))
            assert onion_bins_xyz(x, 0.0, z) == (want, 6)
            assert onion_bins_xyz(0.0, x, z) == (6, want)
            assert onion_bins(np.radians([deg])).tolist() == [want]


def test_half_diff_angles_match_the_arccos_definition():
    # independent numpy form: theta_h = acos(h_z), theta_d = acos(w_i . h), h normalised
    rng = np.random.default_rng(3)
    ti, to = (np.arccos(rng.uniform(0.01, 1, 5000)) for _ in range(2))
    pi_, po = (rng.uniform(0, 2 * np.pi, 5000) for _ in range(2))
    wi, wo = angles_to_local(ti, pi_), angles_to_local(to, po)
    h = wi + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    th, td = half_diff_angles(ti, pi_, to, po)
    assert np.max(np.abs(th - np.arccos(np.clip(h[:, 2], -1, 1)))) < 1e-6
    assert np.max(np.abs(td - np.arccos(np.clip(np.sum(wi * h, -1), -1, 1)))) < 1e-6
    # mirror pair: theta_h = 0, theta_d = theta_i; broadcasting keeps the shape
    th, td = half_diff_angles(np.radians([[30.0]]), 0.0, np.radians(30.0), np.pi)
    assert th.shape == (1, 1) and abs(th[0, 0]) < 1e-6 and td[0, 0] == pytest.approx(np.pi / 6)


def test_coverage_counts_distinct_bins():
    theta = np.zeros(10)
    phi = np.zeros(10)
    assert coverage_4d(theta, phi, theta, phi) == pytest.approx(1 / 28561)
    h = onion_histogram(theta, phi, theta, phi)
    assert h.sum() == 10 and h[6, 6, 6, 6] == 10


def test_dark_fraction():
    mask = np.array([[0, 1, 1], [2, 3, 1]], np.uint8)
    assert dark_fraction(mask) == pytest.approx(2 / 5)


def test_half_diff_specular_configuration():
    # Mirror configuration: theta_h = 0 and theta_d = theta_i.
    th = np.radians([30.0])
    h = half_diff_histogram(th, np.array([0.0]), th, np.array([np.pi]))
    assert h[0, 30] == 1 or h[0, 29] == 1


@pytest.mark.parametrize("name", ("sphere", "surface1", "surface2"))
def test_renderer_bins_agree_with_reference_coverage(small_tables, name):
    img = small_tables[name].image
    lit = img.mask == 1
    cov_kernel, _, onion_kernel, hd_kernel, _, _ = table_statistics(img)
    args = [getattr(img, k)[lit].astype(np.float64) for k in ("theta_i", "phi_i", "theta_v",
                                                               "phi_v")]
    ref = onion_histogram(*args)
    # Identical apart from samples lying within float rounding of a bin edge.
    assert np.abs(ref - onion_kernel).sum() <= max(2, lit.sum() // 10000)
    assert cov_kernel == pytest.approx(coverage_4d(*args), abs=3 / 28561)
    hd_ref = half_diff_histogram(*args)
    assert np.abs(hd_ref - hd_kernel).sum() <= max(4, lit.sum() // 1000)


# ----------------------------------------------------------------------- isotropic domain
def test_iso_domain_has_1183_reachable_cells():
    from brdfdiff.precompute.coverage import N_ISO_CELLS, iso_histogram

    # every combination of bin centres: theta in 13 bins of 90/13 deg, dphi in 13 of 180/13
    c_theta = (np.arange(13) + 0.5) * (np.pi / 2 / 13)
    c_dphi = (np.arange(13) + 0.5) * (np.pi / 13)
    ti, to, dp = np.meshgrid(c_theta, c_theta, c_dphi, indexing="ij")
    h = iso_histogram(ti.ravel(), np.zeros(ti.size), to.ravel(), dp.ravel())
    assert N_ISO_CELLS == 1183 == np.count_nonzero(h)
    lo, hi, _ = np.nonzero(h)
    assert np.all(lo <= hi)
    assert h.sum() == 13**3
    diagonal = h[np.arange(13), np.arange(13)]
    assert np.all(diagonal == 1)  # (b, b, d): one sample each
    off = h[np.triu_indices(13, 1)]
    assert np.all(off == 2)  # (lo, hi, d) and (hi, lo, d) fold onto one cell


def test_iso_bins_are_rotation_and_reciprocity_invariant():
    from brdfdiff.precompute.coverage import coverage_iso, iso_bins

    rng = np.random.default_rng(3)
    n = 20_000
    ti, to = rng.uniform(0, np.pi / 2, (2, n))
    pi_, po = rng.uniform(0, 2 * np.pi, (2, n))
    base = iso_bins(ti, pi_, to, po)
    turn = rng.uniform(-10, 10, n)  # each sample rotated about the normal by its own angle
    np.testing.assert_array_equal(base, iso_bins(ti, pi_ + turn, to, po + turn))
    np.testing.assert_array_equal(base, iso_bins(to, po, ti, pi_))  # i <-> o
    assert 0 < coverage_iso(ti, pi_, to, po) <= 1


def test_iso_bin_rule_closed_form():
    from brdfdiff.precompute.coverage import iso_bins

    d = np.radians
    # theta_i 10 deg (bin 1 of 6.92 deg bins), theta_o 89 deg (12), |dphi| = 350 - 10 = 20 deg
    # wrapped (bin 1 of 13.85 deg bins)
    assert iso_bins(d([10.0]), d([350.0]), d([89.0]), d([10.0]))[0] == (1 * 13 + 12) * 13 + 1
    # the end points fall in the last bins: theta 90 -> 12, dphi 180 -> 12
    assert iso_bins(d([90.0]), d([0.0]), d([0.0]), d([180.0]))[0] == (0 * 13 + 12) * 13 + 12


@pytest.mark.parametrize("name", ["surface2", "waves"])
def test_tables_record_coverage_iso(small_tables, name, tmp_path):
    from brdfdiff.precompute.coverage import N_ISO_CELLS, iso_histogram
    from brdfdiff.tables.schema import read_table, table_info, write_table

    t = small_tables[name]
    path = write_table(tmp_path / "t.h5", t)
    back = read_table(path, load_geometry=False)
    lit = back["mask"] == 1
    again = iso_histogram(*(back[k][lit].astype(np.float64)
                            for k in ("theta_i", "phi_i", "theta_v", "phi_v")))
    np.testing.assert_array_equal(back["iso_histogram"], again)
    assert back.attrs["coverage_iso"] == np.count_nonzero(again) / N_ISO_CELLS
    assert table_info(path)["coverage_iso"] == back.attrs["coverage_iso"] == t.coverage_iso
    # an isotropic cell is a union of rotations: never a smaller share than the 4D cells
    assert t.coverage_iso > t.coverage_4d


@pytest.mark.parametrize("name", ["surface2", "waves", "sphere"])
def test_compiled_iso_histogram_equals_the_numpy_rule(small_tables, name):
    from brdfdiff.precompute.coverage import iso_histogram, lit_iso_histogram

    img = small_tables[name].image
    lit = img.mask == 1
    ref = iso_histogram(*(getattr(img, k)[lit].astype(np.float64)
                          for k in ("theta_i", "phi_i", "theta_v", "phi_v")))
    fast = lit_iso_histogram(img.theta_i, img.phi_i, img.theta_v, img.phi_v, img.mask)
    np.testing.assert_array_equal(fast, ref)  # exactly: the same arithmetic
    np.testing.assert_array_equal(small_tables[name].iso_histogram, ref)
