"""The rich display of a BRDF: its description and isotropy, and the two previews of
:mod:`brdfdiff.brdf.preview` (a sphere render and the incidence-plane curves)."""

from __future__ import annotations

import numpy as np

from brdfdiff.brdf.base import planar_values
from brdfdiff.brdf.preview import incidence_plane_image, sphere_image
from brdfdiff.errors import InvalidInput

from .html import (
    DisplayOptions,
    _e,
    _gallery,
    _kv_table,
    _NOTE,
    _Picture,
    _render,
    _value_text,
    _wrap,
    brdf_label,
)

__all__ = ["brdf_html"]


_BRDF_LEGEND = (
    "Sphere: a point light 45° up and left of the camera, radiance f_r cos(theta_i), the 99th "
    "percentile of the lit luminance at display white, sRGB; tangents along world x. Plane of "
    "incidence: luminance of f_r in 1/sr (log scale) against the signed outgoing angle "
    "theta_o in degrees (negative: back towards the light; positive: the mirror side) for "
    "theta_i 0, 30 and 60°.")


def brdf_html(brdf, opts: DisplayOptions | None = None) -> str:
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
