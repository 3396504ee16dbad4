"""The rotation test judges a change against the BRDF's own scale and its dtype's rounding:
float32 and float16 networks that are isotropic by construction (their inputs drop phi_h) pass,
declared or not, while a GGX with alpha_y 5 % (and 0.05 %) above alpha_x is still found
anisotropic; a close decision says so in the comparison's record."""

from __future__ import annotations

import numpy as np
import pytest

import brdfdiff
from brdfdiff.api import UserBRDF
from brdfdiff.blindspot import pair_domain
from brdfdiff.brdf import BRDFError
from brdfdiff.brdf.isotropy import ROTATION_SAMPLES, rotation_test
from brdfdiff.brdf.models import GGX

F32 = np.float32


def rusinkiewicz32(theta_i, phi_i, theta_o, phi_o):
    """theta_h, theta_d, phi_d in float32, written out as a codec would (independent of
    brdfdiff's conversion): h = normalize(wi + wo), d = R_y(-theta_h) R_z(-phi_h) wi."""
    ti, pi_, to, po = (np.asarray(a, F32) for a in (theta_i, phi_i, theta_o, phi_o))
    wi = np.stack([np.sin(ti) * np.cos(pi_), np.sin(ti) * np.sin(pi_), np.cos(ti)], -1)
    wo = np.stack([np.sin(to) * np.cos(po), np.sin(to) * np.sin(po), np.cos(to)], -1)
    h = wi + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    theta_h = np.arccos(np.clip(h[:, 2], F32(-1), F32(1)))
    phi_h = np.arctan2(h[:, 1], h[:, 0])
    c, s = np.cos(-phi_h), np.sin(-phi_h)
    x, y, z = c * wi[:, 0] - s * wi[:, 1], s * wi[:, 0] + c * wi[:, 1], wi[:, 2]
    c, s = np.cos(-theta_h), np.sin(-theta_h)
    dx, dz = c * x + s * z, -s * x + c * z
    theta_d = np.arccos(np.clip(dz, F32(-1), F32(1)))
    return theta_h, theta_d, np.arctan2(y, dx)


def mlp(seed=3, width=32, dtype=np.float32, bits=None):
    """A small neural BRDF codec: 4 inputs (sqrt(theta_h / 90 deg) as MERL warps it,
    theta_d / 90 deg, cos 2 phi_d, sin 2 phi_d), two ReLU layers, an exp output over
    about 9 decades; random weights, optionally quantized to ``bits`` (per tensor)."""
    rng = np.random.default_rng(seed)
    shapes = [(4, width), (width, width), (width, 3)]
    weights = [rng.normal(0, 1.5 / np.sqrt(a), (a, b)) for a, b in shapes]
    biases = [rng.normal(0, 0.3, b) for _, b in shapes]
    if bits:
        q = 2 ** (bits - 1) - 1

        def quantize(w):
            step = np.abs(w).max() / q
            return np.round(w / step) * step

        weights, biases = [quantize(w) for w in weights], [quantize(b) for b in biases]
    weights = [w.astype(dtype) for w in weights]
    biases = [b.astype(dtype) for b in biases]

    def decoder(theta_i, phi_i, theta_o, phi_o):
        th, td, pd = rusinkiewicz32(theta_i, phi_i, theta_o, phi_o)
        x = np.stack([np.sqrt(th / F32(np.pi / 2)), td / F32(np.pi / 2), np.cos(2 * pd),
                      np.sin(2 * pd)], -1).astype(dtype)
        for w, b in zip(weights[:-1], biases[:-1], strict=True):
            x = np.maximum(x @ w + b, dtype(0))
        return np.exp(dtype(3) * (x @ weights[-1] + biases[-1]) - dtype(2))

    return decoder


def _old_change(evaluate) -> float:
    """The change the rotation test measured before: relative to each value, 1e-6 floor."""
    rng = np.random.default_rng(0)
    n = ROTATION_SAMPLES
    ti, to = (rng.uniform(0.0, np.radians(89.0), n).astype(F32) for _ in range(2))
    pi_, po = (rng.uniform(0.0, 2 * np.pi, n).astype(F32) for _ in range(2))
    base = np.asarray(evaluate(ti, pi_, to, po), np.float64)
    worst = 0.0
    for s in rng.uniform(0.0, 2 * np.pi, 4):
        turned = np.asarray(evaluate(ti, ((pi_ + s) % (2 * np.pi)).astype(F32), to,
                                     ((po + s) % (2 * np.pi)).astype(F32)), np.float64)
        worst = max(worst, float((np.abs(turned - base) / (np.abs(base) + 1e-6)).max()))
    return worst


@pytest.mark.parametrize("bits", [None, 8], ids=["float32", "8-bit"])
def test_a_float32_network_isotropic_by_construction_is_found_isotropic(bits):
    net = mlp(bits=bits)
    out = net(*(np.full(4, v, F32) for v in (0.3, 0.1, 0.5, 2.0)))
    assert out.dtype == np.float32 and out.shape == (4, 3)
    # the case at issue: relative to its own values it changes by more than 1e-4
    assert _old_change(net) > 1e-4
    found = UserBRDF(net, "mlp")
    assert found.isotropic is True and found.isotropy_basis == "rotation test"
    record = found.isotropy_test
    assert record["dtype"] == "float32" and record["close"] is False
    assert record["change"] < record["tolerance"] / 3
    declared = UserBRDF(net, "mlp@8b", field="test", isotropic=True)
    assert declared.isotropic is True and declared.isotropy_basis == "declared"


@pytest.mark.parametrize("bits", [None, 8], ids=["float16", "float16-8-bit"])
def test_a_float16_network_is_judged_with_float16_rounding(bits):
    net = mlp(dtype=np.float16, bits=bits)
    assert net(*(np.full(2, 0.4, F32),) * 4).dtype == np.float16
    assert _old_change(net) > 1e-3  # far above any float32 tolerance
    test = rotation_test(net)
    assert test.isotropic and test.dtype == "float16"
    assert test.tolerance == pytest.approx(1e-3 + 32 * float(np.finfo(np.float16).eps))
    found = UserBRDF(net, "mlp16")
    assert found.isotropic is True and found.isotropy_test["dtype"] == "float16"
    assert UserBRDF(net, "mlp16", isotropic=True).isotropic is True


def _ggx(ratio, dtype=np.float32):
    g = GGX(alpha_x=0.2, alpha_y=0.2 * ratio)

    def decoder(theta_i, phi_i, theta_o, phi_o):
        return g.evaluate(theta_i, phi_i, theta_o, phi_o).astype(dtype)

    return decoder


def test_a_real_anisotropy_is_still_found():
    for aniso in (UserBRDF(_ggx(1.05)), UserBRDF(_ggx(1.05, np.float16))):
        assert aniso.isotropic is False
        assert aniso.isotropy_test["change"] > 5 * aniso.isotropy_test["tolerance"]
    with pytest.raises(BRDFError, match=r"^test: ggx is declared isotropic=True, but turning "
                                        r"both directions about the normal changes its value "
                                        r"by up to 20.\d % of its scale \(tolerance 0.1 %\)"):
        _ = UserBRDF(_ggx(1.05), "ggx", field="test", isotropic=True).isotropic
    assert UserBRDF(_ggx(1.0)).isotropic is True


def test_the_stated_detection_threshold():
    """The docstring's threshold: alpha_y = (1 + 2.2e-4) alpha_x is found anisotropic (a
    close call), 2e-4 is not; float16 output is found anisotropic from 7e-3."""
    assert rotation_test(_ggx(1 + 2.2e-4)).isotropic is False
    assert rotation_test(_ggx(1 + 2.0e-4)).isotropic is True
    assert rotation_test(_ggx(1 + 7.5e-3, np.float16)).isotropic is False
    assert rotation_test(_ggx(1 + 6.5e-3, np.float16)).isotropic is True
    for ratio in (1 + 5e-4, 1.001, 1.01):  # above it: found, whatever the margin
        assert rotation_test(_ggx(ratio)).isotropic is False


def test_a_close_decision_is_in_the_pair_domain_record():
    near = UserBRDF(_ggx(1 + 1.5e-4), "near", field="test")  # isotropic, but only just
    domain, record = pair_domain(GGX(alpha_x=0.2, alpha_y=0.2), near)
    assert domain == "isotropic"
    test = record["test"]["rotation_test"]
    assert test["close"] is True and test["change"] < test["tolerance"] < 3 * test["change"]
    assert "close decision" in test["note"]
    assert "rotation_test" not in record["reference"]  # an analytic model decides by params
    far = UserBRDF(mlp(), "mlp", field="test")
    assert pair_domain(near, far)[1]["test"]["rotation_test"]["close"] is False
    assert "note" not in far.isotropy_test


def test_the_comparison_record_carries_the_rotation_test(tmp_path):
    result = brdfdiff.compare(GGX(alpha_x=0.2, alpha_y=0.2), _ggx(1 + 1.5e-4),
                              surfaces=["surface2"], resolution=(64, 48),
                              metrics=["rmse"], tables=tmp_path)
    iso = result.reproducibility["blind_spot"]["isotropy"]
    assert iso["domain"] == "isotropic"
    assert iso["test"]["rotation_test"]["close"] is True
    assert iso["test"]["rotation_test"]["tolerance"] == pytest.approx(1.0038e-3, rel=1e-4)
