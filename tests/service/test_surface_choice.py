"""The surface a comparison uses when none is named (brdfdiff.surface_choice, issue 31)."""

from __future__ import annotations

import numpy as np
import pytest

import brdfdiff
from brdfdiff.surface_choice import DEFAULT_BY_DOMAIN, PAPER_SURFACE, choose_surfaces

ISO_A = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
ISO_B = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}
ANISO = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.35}}
SIZE = (320, 240)


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    return tmp_path_factory.mktemp("choice-tables")


def test_choose_surfaces_by_domain_with_the_papers_surface_as_fallback():
    known = ["surface2", "waves", "waves-iso"]
    assert choose_surfaces("isotropic", known)[0] == ("waves-iso",)
    assert choose_surfaces("4d", known)[0] == ("waves",)
    names, record = choose_surfaces("4d", ["surface2", "sphere"])
    assert names == (PAPER_SURFACE,) and "not in this table store" in record["reason"]
    with pytest.raises(LookupError, match="name one"):
        choose_surfaces("isotropic", ["sphere"])


def test_an_isotropic_pair_is_compared_on_waves_iso_and_it_sees_most_of_it(tables):
    r = brdfdiff.compare(ISO_A, ISO_B, resolution=SIZE, tables=tables)
    assert list(r.surfaces) == [DEFAULT_BY_DOMAIN["isotropic"]] == ["waves-iso"]
    choice = r.reproducibility["surface_choice"]
    assert choice["chosen"] == "default" and choice["domain"] == "isotropic"
    assert "isotropic" in choice["reason"]
    spot = r.surfaces["waves-iso"].blind_spot
    assert spot.domain == "isotropic" and spot.visible_fraction >= 0.9
    # the paper's surface, named, sees much less of the same pair
    paper = brdfdiff.compare(ISO_A, ISO_B, surfaces=["surface2"], resolution=SIZE,
                             tables=tables)
    assert paper.surfaces["surface2"].blind_spot.visible_fraction < spot.visible_fraction - 0.2
    assert paper.reproducibility["surface_choice"] == {
        "chosen": "named", "surfaces": ["surface2"], "reason": "named by the caller"}
    # the choice travels with the JSON document
    assert r.to_json()["reproducibility"]["surface_choice"] == choice


def test_an_anisotropic_pair_is_compared_on_waves(tables):
    r = brdfdiff.compare(ANISO, ISO_B, resolution=SIZE, tables=tables)
    assert list(r.surfaces) == ["waves"]
    assert r.reproducibility["surface_choice"]["domain"] == "4d"
    assert r.surfaces["waves"].blind_spot.visible_fraction > 0.6


def test_the_gate_default_does_not_warn_for_an_isotropic_ggx_pair(tables):
    report = brdfdiff.check(ISO_A, ISO_B, fail_above={"delta_e2000": 50.0}, resolution=SIZE)
    (outcome,) = report.pairs
    assert [s.surface for s in outcome.surfaces] == ["waves-iso"]
    assert report.exit_code == 0 and report.status == "pass", report.status


def _mlp(seed: int = 3, hidden: int = 16, dtype=np.float32):
    """A small MLP codec (Rusinkiewicz theta_h, theta_d, phi_d -> RGB; no phi_h, so isotropic
    by construction), its weights in ``dtype``."""
    rng = np.random.default_rng(seed)
    w1 = rng.normal(0, 1.0, (3, hidden)).astype(dtype)
    b1 = rng.normal(0, 0.1, hidden).astype(dtype)
    w2 = rng.normal(0, 0.5, (hidden, 3)).astype(dtype)
    b2 = np.full(3, -2.0, dtype)
    return [w1, b1, w2, b2]


def _quantized(weights, bits: int = 8):
    out = []
    for w in weights:
        scale = np.max(np.abs(w)) / (2 ** (bits - 1) - 1)
        out.append((np.round(w / scale) * scale).astype(w.dtype))
    return out


class MLPCodec:
    """A float32 network as codecs ship them, taking the local angles."""

    def __init__(self, weights, name):
        self.weights, self.name = weights, name

    def evaluate(self, theta_i, phi_i, theta_o, phi_o):
        from brdfdiff.precompute.frames import half_diff_angles

        th, td = half_diff_angles(theta_i.astype(np.float64), phi_i.astype(np.float64),
                                  theta_o.astype(np.float64), phi_o.astype(np.float64))
        dphi = np.abs(np.angle(np.exp(1j * (phi_o.astype(np.float64) - phi_i))))
        x = np.stack([th, td, dphi], axis=1).astype(np.float32)
        w1, b1, w2, b2 = self.weights
        h = np.maximum(x @ w1 + b1, 0)
        return np.exp(h @ w2 + b2).astype(np.float32)


def test_a_float32_codec_against_its_8_bit_quantization_is_seen_by_the_default(tables):
    """The question a compression team asks on each commit: found isotropic without a
    declaration, compared on waves-iso, which sees at least 90 % of the difference."""
    ref = MLPCodec(_mlp(), "mlp")
    test = MLPCodec(_quantized(_mlp()), "mlp@8b")
    r = brdfdiff.compare(ref, test, resolution=SIZE, tables=tables)
    assert list(r.surfaces) == ["waves-iso"], r.reproducibility["surface_choice"]
    spot = r.surfaces["waves-iso"].blind_spot
    assert spot.domain == "isotropic" and spot.visible_fraction >= 0.9
    assert r.surfaces["waves-iso"].metrics["delta_e2000"] > 0
