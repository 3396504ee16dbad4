"""Previews of a BRDF computed from its values alone (:func:`~brdfdiff.brdf.values.planar_values`):
a sphere under a point light seen from the light's side (:func:`sphere_image`), and the
luminance of ``f_r`` in the plane of incidence, log scale, for three incidence angles
(:func:`incidence_plane_image`).  Both return uint8 RGB pictures; :func:`brdf_html`, the
notebook display of a BRDF (``BRDF._repr_html_``), shows them with its description.
"""

from __future__ import annotations

import math

import numpy as np

from brdfdiff.display import REC709_LUMA, encode_scaled, exposure_scale, quantize_uint8
from brdfdiff.errors import InvalidInput
from brdfdiff.notebook.html import (
    _NOTE,
    HtmlBudget,
    _e,
    _gallery,
    _kv_table,
    _Picture,
    _render,
    _value_text,
    _wrap,
    brdf_label,
)

from .values import planar_values

__all__ = ["sphere_image", "incidence_plane_image", "brdf_html"]


#: The point light of the sphere picture, from the camera's upper left (world frame, the
#: camera looks down -z): 45 degrees from the view direction.
_SPHERE_LIGHT = np.array([-0.5, 0.5, math.sqrt(0.5)])


def _local(d: np.ndarray, t: np.ndarray, b: np.ndarray, n: np.ndarray):
    """Polar angle and azimuth of world directions ``d`` in the frames (t, b, n)."""
    x = np.einsum("ij,ij->i", d, t)
    y = np.einsum("ij,ij->i", d, b)
    z = np.einsum("ij,ij->i", d, n)
    return np.arccos(np.clip(z, -1.0, 1.0)), np.arctan2(y, x)


def sphere_image(brdf, side: int) -> np.ndarray:
    """A sphere of ``brdf`` under a point light at infinity, 45 degrees up and left of an
    orthographic camera; tangents follow world +x (projected onto each tangent plane).

    Radiance ``f_r cos(theta_i)``, exposed like a comparison (the 99th percentile of the lit
    pixels' luminance is display white, :func:`brdfdiff.display.exposure_scale`) and
    sRGB-encoded.

    Returns
    -------
    ndarray of shape (side, side, 3), uint8
    """
    c = (np.arange(side) + 0.5) / side * 2.0 - 1.0
    x, y = np.meshgrid(c, -c)
    r2 = x * x + y * y
    inside = r2 < 1.0
    n = np.stack([x[inside], y[inside], np.sqrt(1.0 - r2[inside])], axis=1)
    t = np.array([1.0, 0.0, 0.0]) - n[:, :1] * n  # world +x on the tangent plane
    length = np.linalg.norm(t, axis=1, keepdims=True)
    t = np.where(length > 1e-6, t / np.maximum(length, 1e-12), [0.0, 1.0, 0.0])
    b = np.cross(n, t)
    light = np.broadcast_to(_SPHERE_LIGHT, n.shape)
    view = np.broadcast_to(np.array([0.0, 0.0, 1.0]), n.shape)
    ti, pi_ = _local(light, t, b, n)
    to, po = _local(view, t, b, n)
    f = planar_values(brdf, *(a.astype(np.float32) for a in (ti, pi_, to, po)))  # (3, N)
    cos_i = np.clip(np.cos(ti), 0.0, None)
    img = np.zeros((side, side, 3), np.float32)
    img[inside] = (f * cos_i).T
    lit = inside.copy()
    lit[inside] = cos_i > 0
    s, _ = exposure_scale(img, lit)
    out = quantize_uint8(encode_scaled(img, s))
    out[~inside] = 245  # the page, not black: dark parts of the sphere stay visible
    return out


#: Incidence angles (degrees) of the incidence-plane curves, and their colours.
_PLANE_THETAS = (0.0, 30.0, 60.0)
_PLANE_RGB = ((31, 119, 180), (255, 127, 14), (44, 160, 44))


def incidence_plane_image(brdf, side: int, decades: float = 4.0) -> np.ndarray:
    """The luminance of ``f_r`` in the plane of incidence (``phi_i = 0``), log scale, against
    the signed outgoing angle (negative: back towards the light, ``phi_o = 0``; positive: the
    mirror side, ``phi_o = pi``), one curve per incidence angle 0, 30, 60 degrees.

    Returns
    -------
    ndarray of shape (side, 3 side / 2, 3), uint8 (at least 120 x 180)
    """
    # PIL loads here, when a notebook draws the curves: BRDF modules import this module, and
    # the wheel's kernel build imports them where only numpy, numba and h5py are installed
    from PIL import Image, ImageDraw

    h = max(120, side)
    w = max(180, side * 3 // 2)
    signed = np.linspace(-89.5, 89.5, 180)
    curves = []
    for theta in _PLANE_THETAS:
        n = signed.size
        ti = np.full(n, math.radians(theta), np.float32)
        to = np.radians(np.abs(signed)).astype(np.float32)
        po = np.where(signed < 0, 0.0, math.pi).astype(np.float32)
        f = planar_values(brdf, ti, np.zeros(n, np.float32), to, po)
        curves.append(REC709_LUMA.astype(np.float64) @ f.astype(np.float64))
    top_value = max(float(np.max(cv)) for cv in curves)
    top = math.ceil(math.log10(top_value)) if top_value > 0 else 0
    bottom = top - decades
    left, right, upper, lower = 34, 6, 14, 16
    img = Image.new("RGB", (w, h), (255, 255, 255))
    d = ImageDraw.Draw(img)
    pw, ph = w - left - right, h - upper - lower

    def px(deg):
        return left + (deg + 90.0) / 180.0 * pw

    def py(logv):
        return upper + (top - logv) / (top - bottom) * ph

    for k in range(int(decades) + 1):
        yy = py(top - k)
        d.line([(left, yy), (w - right, yy)], fill=(225, 225, 225))
        d.text((2, yy - 5), f"1e{top - k}", fill=(90, 90, 90))
    for deg in (-90, -45, 0, 45, 90):
        d.line([(px(deg), upper), (px(deg), h - lower)], fill=(235, 235, 235))
        label = f"{deg}"
        d.text((px(deg) - 3 * len(label), h - lower + 2), label, fill=(90, 90, 90))
    d.rectangle([left, upper, w - right, h - lower], outline=(150, 150, 150))
    for values, rgb in zip(curves, _PLANE_RGB, strict=True):
        logv = np.log10(np.maximum(values, 10.0 ** (bottom - 1)))
        pts = [(px(a), py(min(max(v, bottom), top))) for a, v in zip(signed, logv, strict=True)]
        d.line(pts, fill=rgb, width=2)
    x = left + 4
    for theta, rgb in zip(_PLANE_THETAS, _PLANE_RGB, strict=True):
        label = f"theta_i {theta:.0f}"
        d.text((x, 1), label, fill=rgb)
        x += 6 * len(label) + 8
    return np.asarray(img)


_BRDF_LEGEND = (
    "Sphere: a point light 45° up and left of the camera, radiance f_r cos(theta_i), the 99th "
    "percentile of the lit luminance at display white, sRGB; tangents along world x. Plane of "
    "incidence: luminance of f_r in 1/sr (log scale) against the signed outgoing angle "
    "theta_o in degrees (negative: back towards the light; positive: the mirror side) for "
    "theta_i 0, 30 and 60°.")


def brdf_html(brdf, opts: HtmlBudget | None = None) -> str:
    """The rich display of a BRDF: its description and isotropy, a sphere render and its
    incidence-plane curves (both computed from ``evaluate`` alone; a BRDF whose evaluation
    fails with bad input gets the error in words instead)."""
    try:
        desc = brdf.describe()
    except NotImplementedError:
        desc = None
    try:
        iso = brdf.isotropic
        isotropy = ("unknown" if iso is None else "yes" if iso else "no") + \
            f" ({getattr(brdf, 'isotropy_basis', 'unknown')})"
    except InvalidInput as exc:  # a user BRDF declared isotropic that fails the rotation test
        isotropy = f"not decided: {exc}"
    rows = [("name", _e(getattr(brdf, "name", type(brdf).__name__)))]
    if isinstance(desc, dict):
        rows.append(("label", f"<code>{_e(brdf_label(desc))}</code>"))
        for key, value in desc.items():
            if key in ("params", "lobes") or key == "name":
                continue
            rows.append((key, _e(_value_text(value))))
        for key, value in desc.get("params", {}).items():
            rows.append((key, _e(_value_text(value))))
        for k, lobe in enumerate(desc.get("lobes", [])):
            rows.append((f"lobe {k}", f"<code>{_e(brdf_label(lobe))}</code>"))
    rows.append(("isotropic", _e(isotropy)))
    body = [f"<div><b>{_e(type(brdf).__name__)}</b> {_e(getattr(brdf, 'name', ''))}</div>",
            _NOTE, _kv_table(rows)]
    try:  # one evaluation first: a BRDF that cannot be evaluated is said so, in words
        z = np.zeros(1, np.float32)
        planar_values(brdf, z + 0.5, z, z + 0.5, z + 3.0)
    except InvalidInput as exc:
        body.append(f'<p class="fail">No picture: evaluate failed: {_e(exc)}</p>')
        return _render(_wrap(body), opts)
    name = getattr(brdf, "name", "brdf")
    body += _gallery([
        _Picture(f"{name}: sphere", lambda side: sphere_image(brdf, side), 2),
        _Picture(f"{name}: plane of incidence",
                 lambda side: incidence_plane_image(brdf, side), 1),
    ])
    body.append(f'<p class="note">{_e(_BRDF_LEGEND)}</p>')
    return _render(_wrap(body), opts)
