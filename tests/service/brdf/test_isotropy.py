"""Isotropy as a property of every BRDF (brdfdiff.brdf.isotropy), checked against the
rotation test, which evaluates the BRDF itself under joint turns about the normal."""

from __future__ import annotations

import numpy as np
import pytest

from brdfdiff.brdf import BRDFError, parse_material
from brdfdiff.brdf.filters import apply_filter
from brdfdiff.brdf.isotropy import rotation_test
from brdfdiff.brdf.loader import load_brdf
from brdfdiff.brdf.measured.grid import write_grid
from brdfdiff.brdf.measured.merl import write_merl
from brdfdiff.brdf.measured.rgl import tabulate_microfacet_rgl
from brdfdiff.brdf.measured.utia import UTIABRDF, read_utia_array, write_utia

ISO_GGX = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}
ANISO_GGX = {"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.4}}

ANALYTIC = [
    ({"model": "lambert", "params": {}}, True),
    ({"model": "phong", "params": {}}, True),
    ({"model": "blinn_phong", "params": {}}, True),
    (ISO_GGX, True),
    (ANISO_GGX, False),
    ({"model": "beckmann", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}, True),
    ({"model": "beckmann", "params": {"alpha_x": 0.2, "alpha_y": 0.35}}, False),
    ({"model": "ward", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}, True),
    ({"model": "ward", "params": {"alpha_x": 0.1, "alpha_y": 0.3}}, False),
    ({"model": "ashikhmin_shirley", "params": {"nu": 100.0, "nv": 100.0}}, True),
    ({"model": "ashikhmin_shirley", "params": {"nu": 10.0, "nv": 500.0}}, False),
]


@pytest.mark.parametrize(("spec", "expected"), ANALYTIC,
                         ids=[f"{s['model']}-{e}" for s, e in ANALYTIC])
def test_analytic_models_know_it_from_their_parameters(spec, expected):
    brdf = parse_material(spec)
    assert brdf.isotropic is expected and brdf.isotropy_basis == "parameters"
    assert rotation_test(brdf.evaluate).isotropic is expected  # the values agree


def test_lobe_sums_know_it_from_their_lobes():
    iso = parse_material({"lobes": [{"model": "lambert", "params": {}}, ISO_GGX]})
    aniso = parse_material({"lobes": [{"model": "lambert", "params": {}}, ANISO_GGX]})
    assert iso.isotropic is True and iso.isotropy_basis == "lobes"
    assert aniso.isotropic is False
    assert rotation_test(aniso.evaluate).isotropic is False


@pytest.mark.parametrize(("spec", "expected"), [(ISO_GGX, True), (ANISO_GGX, False)])
def test_tabulated_files_decide_from_their_content(tmp_path, spec, expected):
    brdf = parse_material(spec)
    write_utia(tmp_path / "u.bin", brdf)
    write_grid(tmp_path / "g.h5", brdf)
    for name in ("u.bin", "g.h5"):
        loaded = load_brdf(str(tmp_path / name))
        assert loaded.isotropic is expected, name
        assert loaded.isotropy_basis == "content"


def test_merl_is_isotropic_by_format_and_rgl_by_metadata(tmp_path):
    write_merl(tmp_path / "m.binary", parse_material(ISO_GGX))
    merl = load_brdf(str(tmp_path / "m.binary"))
    assert merl.isotropic is True and merl.isotropy_basis == "format"
    tabulate_microfacet_rgl(tmp_path / "iso.bsdf", parse_material(ISO_GGX), 0.3, 0.3,
                            n_theta_i=4, res=8, ndf_res=16)
    tabulate_microfacet_rgl(tmp_path / "aniso.bsdf", parse_material(ANISO_GGX), 0.1, 0.4,
                            n_theta_i=4, n_phi_i=5, res=8, ndf_res=16)
    iso, aniso = (load_brdf(str(tmp_path / f)) for f in ("iso.bsdf", "aniso.bsdf"))
    assert (iso.isotropic, aniso.isotropic) == (True, False)
    assert iso.isotropy_basis == aniso.isotropy_basis == "metadata"


def test_filters_keep_or_drop_isotropy(tmp_path):
    write_utia(tmp_path / "a.bin", parse_material(ANISO_GGX))
    write_utia(tmp_path / "i.bin", parse_material(ISO_GGX))
    aniso, iso = read_utia_array(tmp_path / "a.bin"), read_utia_array(tmp_path / "i.bin")

    def judged(values):
        return UTIABRDF(values, "filtered.bin", b"").isotropic

    assert judged(apply_filter(aniso, "flattening", 1.0)) is True  # the isotropic version
    assert judged(apply_filter(aniso, "flattening", 0.5)) is False
    assert judged(apply_filter(aniso, "resampling", 30.0)) is False
    assert judged(apply_filter(aniso, "smoothing", 6.0)) is False
    assert judged(apply_filter(iso, "smoothing", 6.0)) is True  # commutes with a turn
    # resampling on a 30-degree grid ties the values to the absolute azimuth (its
    # interpolation weights): even an isotropic table keeps only 30-degree turns
    assert judged(apply_filter(iso, "resampling", 30.0)) is False
    assert judged(apply_filter(iso, "resampling", 7.5)) is True  # the native step: identity


def _iso_user(theta_i, phi_i, theta_o, phi_o):
    value = 0.2 + 0.1 * np.cos(phi_i - phi_o) * np.cos(theta_i) * np.cos(theta_o)
    return np.repeat(value[:, None], 3, axis=1) / np.pi


def _aniso_user(theta_i, phi_i, theta_o, phi_o):
    value = 0.2 + 0.1 * np.cos(2 * phi_i) ** 2 * np.cos(theta_o)
    return np.repeat(value[:, None], 3, axis=1) / np.pi


def test_user_brdfs_declare_it_or_the_rotation_test_decides():
    from brdfdiff.api import UserBRDF

    assert UserBRDF(_iso_user).isotropic is True
    assert UserBRDF(_iso_user).isotropy_basis == "rotation test"
    assert UserBRDF(_aniso_user).isotropic is False
    declared = UserBRDF(_iso_user, isotropic=True)
    assert declared.isotropic is True and declared.isotropy_basis == "declared"
    trusted = UserBRDF(_iso_user, isotropic=False)  # a declared False is taken as said
    assert trusted.isotropic is False and trusted.isotropy_basis == "declared"
    liar = UserBRDF(_aniso_user, name="codec", field="test", isotropic=True)
    with pytest.raises(BRDFError, match=r"^test: codec is declared isotropic=True, but turning"):
        _ = liar.isotropic
    with pytest.raises(TypeError, match="isotropic must be True, False or None"):
        UserBRDF(_iso_user, isotropic="yes")


def test_a_function_can_carry_its_declaration():
    from brdfdiff.api import _as_brdf

    def decoder(theta_i, phi_i, theta_o, phi_o):
        return _aniso_user(theta_i, phi_i, theta_o, phi_o)

    decoder.isotropic = False
    brdf = _as_brdf(decoder, "test")
    assert brdf.isotropic is False and brdf.isotropy_basis == "declared"
