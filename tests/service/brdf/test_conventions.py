"""User BRDFs in three argument conventions (brdfdiff.brdf.conventions): the conversions
against textbook formulas, explicit rotation matrices and MERL's own tables, the three
conventions against each other on rendered images, and outputs numpy converts
(``__array__``, DLPack)."""

from __future__ import annotations

import numpy as np
import pytest

import brdfdiff
from brdfdiff.api import UserBRDF
from brdfdiff.brdf import BRDFError
from brdfdiff.brdf.conventions import spherical_to_cartesian, spherical_to_rusinkiewicz
from brdfdiff.brdf.measured.merl import MERL_SCALE, write_merl
from brdfdiff.errors import InvalidInput
from brdfdiff.precompute.frames import half_diff_angles

SMALL = (160, 120)


def _angles(n=4096, seed=7, dtype=np.float32):
    rng = np.random.default_rng(seed)
    ti, to = (rng.uniform(0, np.radians(89.5), n) for _ in range(2))
    pi_, po = (rng.uniform(0, 2 * np.pi, n) for _ in range(2))
    return tuple(a.astype(dtype) for a in (ti, pi_, to, po))


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((len(a), 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1], m[:, 2, 2] = c, -s, s, c, 1
    return m


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((len(a), 3, 3))
    m[:, 0, 0], m[:, 0, 2], m[:, 2, 0], m[:, 2, 2], m[:, 1, 1] = c, s, -s, c, 1
    return m


def _unit(theta, phi):
    """The textbook spherical-to-Cartesian formula, float64."""
    theta, phi = np.float64(theta), np.float64(phi)
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi),
                     np.cos(theta)], -1)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_cartesian_is_the_textbook_formula_in_the_input_dtype(dtype):
    ti, pi_, to, po = _angles(dtype=dtype)
    wi, wo = spherical_to_cartesian(ti, pi_, to, po)
    assert wi.dtype == wo.dtype == dtype and wi.shape == (len(ti), 3)
    assert wi.flags.c_contiguous
    tol = 1e-6 if dtype == np.float32 else 1e-14
    np.testing.assert_allclose(wi, _unit(ti.astype(np.float64), pi_.astype(np.float64)),
                               atol=tol)
    np.testing.assert_allclose(wo, _unit(to.astype(np.float64), po.astype(np.float64)),
                               atol=tol)


def test_rusinkiewicz_is_the_papers_rotation_and_inverts_exactly():
    """d = R_y(-theta_h) R_z(-phi_h) wi with explicit matrices (Rusinkiewicz 1998, MERL);
    turning (theta_d, phi_d) and its mirror back by R_z(phi_h) R_y(theta_h) gives wi, wo."""
    ti, pi_, to, po = _angles()
    th, ph, td, pd = spherical_to_rusinkiewicz(ti, pi_, to, po)
    assert {a.dtype for a in (th, ph, td, pd)} == {np.dtype(np.float32)}
    assert (ph >= 0).all() and (ph < 2 * np.pi).all() and (pd >= 0).all()
    assert (pd < 2 * np.pi).all() and (th <= np.pi / 2).all() and (td <= np.pi / 2).all()
    wi = _unit(ti, pi_)
    wo = _unit(to, po)
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1, keepdims=True)
    th64 = np.arccos(h[:, 2])
    ph64 = np.arctan2(h[:, 1], h[:, 0]) % (2 * np.pi)
    d = np.einsum("nij,njk,nk->ni", _ry(-th64), _rz(-ph64), wi)
    np.testing.assert_allclose(th, th64, atol=2e-6)
    np.testing.assert_allclose(np.cos(ph - ph64), 1, atol=1e-9)  # same angle mod 2 pi
    np.testing.assert_allclose(td, np.arccos(np.clip(d[:, 2], -1, 1)), atol=2e-5)
    np.testing.assert_allclose(np.cos(pd), d[:, 0] / np.hypot(d[:, 0], d[:, 1]), atol=1e-4)
    np.testing.assert_allclose(np.sin(pd), d[:, 1] / np.hypot(d[:, 0], d[:, 1]), atol=1e-4)
    # inverse, from the returned angles alone
    turn = np.einsum("nij,njk->nik", _rz(np.float64(ph)), _ry(np.float64(th)))
    dd = _unit(td, pd)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", turn, dd), wi, atol=1e-5)
    mirror = dd * np.array([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(np.einsum("nij,nj->ni", turn, mirror), wo, atol=1e-5)
    # theta_h, theta_d as brdfdiff's frames compute them
    ref_h, ref_d = half_diff_angles(ti, pi_, to, po)
    np.testing.assert_allclose(th, ref_h, atol=2e-6)
    np.testing.assert_allclose(td, ref_d, atol=2e-5)
    # float64 in, float64 out
    assert spherical_to_rusinkiewicz(*_angles(16, dtype=np.float64))[3].dtype == np.float64


@pytest.mark.parametrize("n_phi_d", [180, 360])
def test_rusinkiewicz_follows_merls_tables(tmp_path, n_phi_d):
    """MERL's writer puts each bin centre (theta_h, theta_d, phi_d) through its inverse; a
    Rusinkiewicz user BRDF that returns its own arguments gets them back."""
    span = np.pi if n_phi_d == 180 else 2 * np.pi

    def echo(theta_h, theta_d, phi_d):
        out = np.stack([theta_h, theta_d, phi_d % span], -1)
        return out * np.asarray(MERL_SCALE, np.float32)  # the writer divides by the scale

    write_merl(tmp_path / "echo.binary", UserBRDF(echo, convention="rusinkiewicz"), n_phi_d)
    raw = np.fromfile(tmp_path / "echo.binary", "<f8", offset=12).reshape(3, 90, 90, n_phi_d)
    th = ((np.arange(90) + 0.5) / 90) ** 2 * np.pi / 2
    td = (np.arange(90) + 0.5) / 90 * np.pi / 2
    pd = (np.arange(n_phi_d) + 0.5) / n_phi_d * span
    valid = raw[0] >= 0
    assert valid.mean() > 0.5
    g_th, g_td, g_pd = np.meshgrid(th, td, pd, indexing="ij")
    # float32 angles: theta_h near 0 has an ill-conditioned phi_d; compare away from it
    keep = valid & (g_th > 0.01) & (g_td > 0.01)
    np.testing.assert_allclose(raw[0][keep], g_th[keep], atol=1e-5)
    np.testing.assert_allclose(raw[1][keep], g_td[keep], atol=1e-5)
    np.testing.assert_allclose(raw[2][keep], g_pd[keep], atol=1e-3)


# ---------------------------------------------------- one BRDF written three ways
AX, AY, PSI, KD, KS, F0 = 0.15, 0.35, np.radians(30), np.array([0.4, 0.3, 0.2]), 0.8, 0.05


def _value(cos_i, cos_o, tan2_slope, cos_d, twist):
    """Lambert with a cos_i cos_o term and a non-reciprocal ``1 + 0.3 (cos_i - cos_o) +
    0.3 twist`` factor (``twist = (h x wi)_z = sin theta_h sin theta_d sin phi_d``: the sign
    conventions of phi_d), plus a Beckmann-like lobe with axes turned by PSI from the tangent
    (``tan2_slope``: the sign and origin of phi_h) and Schlick's Fresnel."""
    lobe = np.exp(-tan2_slope) / np.pi / AX / AY
    fresnel = F0 + (1 - F0) * (1 - cos_d) ** 5
    spec = KS * lobe * fresnel / np.maximum(4 * cos_i * cos_o, 1e-3)
    diffuse = KD / np.pi * (1 + 0.2 * cos_i * cos_o)[:, None]
    out = (diffuse + spec[:, None]) * (1 + 0.3 * (cos_i - cos_o) + 0.3 * twist)[:, None]
    out[(cos_i <= 0) | (cos_o <= 0)] = 0
    return out


def _slope(x, y):
    """tan^2 theta_h (cos^2 / ax^2 + sin^2 / ay^2) of (phi_h - PSI), from h_x, h_y over h_z."""
    u = np.cos(PSI) * x + np.sin(PSI) * y
    v = -np.sin(PSI) * x + np.cos(PSI) * y
    return (u / AX) ** 2 + (v / AY) ** 2


def spherical_form(theta_i, phi_i, theta_o, phi_o):
    wi, wo = _unit(theta_i, phi_i), _unit(theta_o, phi_o)
    return cartesian_form(wi, wo)


def cartesian_form(wi, wo):
    wi, wo = np.float64(wi), np.float64(wo)
    h = wi + wo
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    tan2 = _slope(h[:, 0] / h[:, 2], h[:, 1] / h[:, 2])
    twist = h[:, 0] * wi[:, 1] - h[:, 1] * wi[:, 0]
    return _value(wi[:, 2], wo[:, 2], tan2, np.sum(wi * h, axis=1), twist)


def rusinkiewicz_form(theta_h, phi_h, theta_d, phi_d):
    th, ph, td, pd = (np.float64(a) for a in (theta_h, phi_h, theta_d, phi_d))
    tan2 = _slope(np.tan(th) * np.cos(ph), np.tan(th) * np.sin(ph))
    dx, dz = np.sin(td) * np.cos(pd), np.cos(td)
    cos_i = -np.sin(th) * dx + np.cos(th) * dz  # z of R_z(phi_h) R_y(theta_h) d
    cos_o = np.sin(th) * dx + np.cos(th) * dz  # and of its mirror (-dx, -dy, dz)
    twist = np.sin(th) * np.sin(td) * np.sin(pd)
    return _value(cos_i, cos_o, tan2, dz, twist)


def test_three_conventions_render_the_same_image(tmp_path):
    forms = {"spherical": spherical_form, "cartesian": cartesian_form,
             "rusinkiewicz": rusinkiewicz_form}
    images = {c: brdfdiff.render(brdfdiff.user_brdf(f, convention=c, isotropic=False),
                                 "surface2", SMALL, tables=tmp_path)
              for c, f in forms.items()}
    ref = images["spherical"]
    assert ref.shape == (SMALL[1], SMALL[0], 3) and ref.max() > 1e-3
    assert (ref.max(axis=2) > 0.1 * ref.max()).mean() > 0.05  # lit, not a few pixels
    scale = float(ref.max())
    for c in ("cartesian", "rusinkiewicz"):
        np.testing.assert_allclose(images[c], ref, rtol=2e-4, atol=2e-6 * scale, err_msg=c)
    # an isotropic BRDF as three arguments (no phi_h) against its spherical form
    iso = brdfdiff.user_brdf(_iso, convention="rusinkiewicz")
    assert iso.isotropic is True

    def iso_sph(theta_i, phi_i, theta_o, phi_o):
        th, _, td, pd = spherical_to_rusinkiewicz(theta_i, phi_i, theta_o, phi_o)
        return _iso(th, td, pd)

    np.testing.assert_allclose(brdfdiff.render(iso, "surface2", SMALL, tables=tmp_path),
                               brdfdiff.render(iso_sph, "surface2", SMALL, tables=tmp_path),
                               rtol=1e-6)


def _iso(theta_h, theta_d, phi_d):
    return np.stack([np.exp(-np.tan(theta_h) ** 2 / 0.04) * (1 + 0.1 * np.cos(2 * phi_d)),
                     np.cos(theta_d) * 0.3, 0.1 + 0 * theta_h], -1)


def test_a_rusinkiewicz_brdf_gets_phi_h_only_when_declared_anisotropic():
    calls = []

    def three(theta_h, theta_d, phi_d):
        calls.append(3)
        return np.ones((len(theta_h), 3), np.float32)

    def four(theta_h, phi_h, theta_d, phi_d):
        calls.append(4)
        return np.ones((len(theta_h), 3), np.float32)

    args = _angles(8)
    UserBRDF(three, convention="rusinkiewicz").evaluate(*args)
    UserBRDF(three, convention="rusinkiewicz", isotropic=True).evaluate(*args)
    UserBRDF(four, convention="rusinkiewicz", isotropic=False).evaluate(*args)
    assert calls == [3, 3, 4]


# ------------------------------------------------------------------ outputs
class ArrayLike:
    """Only ``__array__`` (as a tensor library's object)."""

    def __init__(self, values):
        self._values = values

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self._values, dtype)


class DLPackOnly:
    """Only the DLPack protocol, on the CPU (np.asarray cannot read it)."""

    def __init__(self, values, device=None):
        self._values = np.ascontiguousarray(values)
        self._device = device

    def __dlpack__(self, **kwargs):
        if self._device is not None:  # as a GPU tensor asked for host memory
            raise BufferError(f"cannot export device {self._device} memory to the CPU")
        return self._values.__dlpack__(**kwargs)

    def __dlpack_device__(self):
        return self._device or self._values.__dlpack_device__()


def test_array_like_and_dlpack_outputs_are_read(tmp_path):
    assert np.asarray(DLPackOnly(np.ones((2, 3)))).dtype == object  # needs np.from_dlpack
    values = {}
    for kind, wrap in (("ndarray", lambda a: a), ("array", ArrayLike), ("dlpack", DLPackOnly)):
        def decoder(wi, wo, wrap=wrap):
            return wrap(cartesian_form(wi, wo).astype(np.float32))

        values[kind] = brdfdiff.render(brdfdiff.user_brdf(decoder, convention="cartesian"),
                                       "surface2", SMALL, tables=tmp_path)
    np.testing.assert_array_equal(values["array"], values["ndarray"])
    np.testing.assert_array_equal(values["dlpack"], values["ndarray"])
    args = _angles(16)
    out = UserBRDF(lambda *a: DLPackOnly(np.full((16, 3), 0.25, np.float16))).evaluate(*args)
    assert out.dtype == np.float32 and (out == 0.25).all()


def test_an_output_numpy_cannot_read_is_named():
    args = _angles(16)
    on_gpu = UserBRDF(lambda *a: DLPackOnly(np.ones((16, 3)), device=(2, 0)), "net", "test")
    with pytest.raises(BRDFError, match=r"^test: net.evaluate returned DLPackOnly that numpy "
                                        r"cannot read through DLPack \(device \(2, 0\)\).*"
                                        r"return a CPU array"):
        on_gpu.evaluate(*args)
    with pytest.raises(BRDFError, match="complex values"):
        UserBRDF(lambda *a: np.ones((16, 3), complex), "net", "test").evaluate(*args)
    with pytest.raises(BRDFError, match=r"returned shape \(16,\), expected \(16, 3\)"):
        UserBRDF(lambda wi, wo: wi[:, 0], "net", "test", convention="cartesian").evaluate(*args)


def test_the_convention_is_an_argument_or_an_attribute(tmp_path):
    with pytest.raises(InvalidInput, match=r"^test: convention must be one of 'spherical', "
                                           r"'cartesian', 'rusinkiewicz', got 'polar'"):
        UserBRDF(cartesian_form, field="test", convention="polar")

    class Decoder:
        name = "decoder"
        convention = "cartesian"
        isotropic = False

        def evaluate(self, wi, wo):
            return cartesian_form(wi, wo)

    result = brdfdiff.compare(brdfdiff.user_brdf(spherical_form, isotropic=False), Decoder(),
                              surfaces=["surface2"], resolution=SMALL, metrics=["rmse"],
                              tables=tmp_path, blind_spot=False)
    assert result.surfaces["surface2"].metrics["rmse"] < 1e-6
    assert result.test == {"kind": "user", "name": "decoder", "convention": "cartesian"}
    assert "convention=cartesian" in repr(brdfdiff.user_brdf(Decoder(),
                                                             convention="cartesian"))
