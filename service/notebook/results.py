"""The rich display of a comparison (:class:`~brdfdiff.results.CompareResult` and its
:class:`~brdfdiff.results.SurfaceResult`): per surface, the metrics with the direction that is
better, the share of the BRDF difference the surface sees (with the CLI's and the gate's
warning below :data:`~brdfdiff.metrics.directions.DEFAULT_WARN_VISIBLE_FRACTION`), thumbnails
of both renders, of the difference maps the result holds (drawn as ``brdfdiff compare --maps``
and the HTTP service draw them, :func:`brdfdiff.maps.map_heatmap`) and of the blind-spot
picture (:func:`brdfdiff.blindspot.blindspot_image`).

The thumbnails of renders and maps (:func:`_thumb_display`, :func:`_thumb_map`) and the metric
directions (:func:`metric_direction`) serve the gate's and the batch's displays too.
"""

from __future__ import annotations

import numpy as np

from brdfdiff.blindspot import blindspot_image
from brdfdiff.display import quantize_uint8
from brdfdiff.errors import InvalidInput
from brdfdiff.maps import map_heatmap
from brdfdiff.metrics.directions import DEFAULT_WARN_VISIBLE_FRACTION, direction

from .html import (
    _NOTE,
    HtmlBudget,
    _area,
    _cells_picture,
    _e,
    _factor,
    _gallery,
    _kv_table,
    _num,
    _percent,
    _Picture,
    _render,
    _wrap,
    brdf_label,
)

__all__ = ["compare_html", "surface_html", "metric_direction"]


def metric_direction(key: str) -> str | None:
    """``"lower"`` or ``"higher"`` is better for a metric value name (``delta_e2000_p95``
    counts as ``delta_e2000``): :func:`brdfdiff.metrics.directions.direction`, the gate's; None
    for a name it does not know."""
    try:
        return direction(key)
    except InvalidInput:
        return None


_BETTER = {"lower": "lower ↓", "higher": "higher ↑"}


def _thumb_display(display: np.ndarray, side: int) -> np.ndarray:
    """uint8 thumbnail of a display-encoded image (float in [0, 1], or uint8)."""
    arr = np.asarray(display)
    scale = 255.0 if arr.dtype == np.uint8 else 1.0
    small = _area(arr, _factor(arr.shape, side))
    return quantize_uint8(small / np.float32(scale))


def _thumb_map(name: str, values: np.ndarray, side: int) -> np.ndarray:
    """The heat map of difference map ``name`` at thumbnail size (brdfdiff.maps.map_heatmap)."""
    m = np.asarray(values, np.float32)
    finite = np.isfinite(m)
    lo, hi = (float(m[finite].min()), float(m[finite].max())) if finite.any() else (0.0, 0.0)
    if not finite.all():  # map_heatmap draws finite maps: non-finite pixels as the extremes
        m = np.nan_to_num(m, nan=lo, posinf=hi, neginf=lo)
    # the colour range of the full map (the full-size PNG's), not of its block averages
    return map_heatmap(name, _area(m, _factor(m.shape, side)), data_range=(lo, hi))


# ------------------------------------------------------------------------------- comparing
def _blind_spot_html(report, surface: str) -> str:
    """The blind-spot paragraph of a surface, with the CLI's and the gate's warning."""
    if report is None:
        return '<p class="note">Blind spot: not computed (blind_spot=False).</p>'
    if report.visible_fraction is None:
        return f"<p>Blind spot: {_e(report.reason)}</p>"
    domain = ("isotropic domain (1,183 cells; both BRDFs are isotropic)"
              if report.domain == "isotropic" else "4D domain (13^4 onion cells)")
    out = [f"<p><b>{_e(surface)}</b> sees <b>{_percent(report.visible_fraction)}</b> of the "
           f"BRDF difference on the {_e(domain)} (domain_error {_num(report.domain_error)}, "
           f"seen_error {_num(report.seen_error)}, {_e(report.measure)})</p>"]
    if report.visible_fraction < DEFAULT_WARN_VISIBLE_FRACTION:
        out.append('<p class="warn">⚠ Warning: most of this difference lies where the surface '
                   "does not look.</p>")
    if report.unseen_regions:
        items = "".join(f"<li>{_e(r['description'])}</li>" for r in report.unseen_regions)
        out.append(f"<div>Largest unseen regions:<ul>{items}</ul></div>")
    return "".join(out)


def _metrics_table(s) -> str:
    views = list(getattr(s, "views", []) or [])
    head = "<tr><th>metric</th><th>value</th><th>better</th>" + "".join(
        f"<th>view {k}</th>" for k in range(len(views))) + "</tr>"
    rows = []
    for key, value in s.metrics.items():
        better = _BETTER.get(metric_direction(key), "–")
        cells = "".join(f'<td class="num">{_e(_num(v.get(key)))}</td>' for v in views)
        rows.append(f'<tr><td>{_e(key)}</td><td class="num">{_e(_num(value))}</td>'
                    f"<td>{_e(better)}</td>{cells}</tr>")
    if not rows:
        rows.append('<tr><td colspan="3" class="note">no metric computed</td></tr>')
    return f"<table><thead>{head}</thead><tbody>{''.join(rows)}</tbody></table>"


def _surface_parts(s) -> list:
    """The HTML parts of one surface: heading, metrics, blind spot, thumbnails."""
    t = s.table or {}
    facts = [f"{t['width']}×{t['height']}" if "width" in t else None,
             f"coverage_4d {_percent(t.get('coverage_4d'))}" if "coverage_4d" in t else None,
             f"coverage_iso {_percent(t.get('coverage_iso'))}" if "coverage_iso" in t else None,
             f"dark_fraction {_num(t.get('dark_fraction'))}" if "dark_fraction" in t else None,
             f"{t['lit_pixels']:,} lit pixels" if "lit_pixels" in t else None,
             f"{t['views']} views (metrics: the mean over the views)" if "views" in t else None]
    head = f"<h4>{_e(s.name)}</h4><div>{_e(' · '.join(f for f in facts if f))}</div>"
    pictures = [
        _Picture(f"{s.name}: reference", lambda side: _thumb_display(s.reference_display, side),
                 3),
        _Picture(f"{s.name}: test", lambda side: _thumb_display(s.test_display, side), 3),
    ]
    for name, values in s.maps.items():
        pictures.append(_Picture(f"{s.name}: {name} map",
                                 lambda side, n=name, v=values: _thumb_map(n, v, side), 1))
    if s.blind_spot is not None and s.blind_spot.visible_fraction is not None and \
            getattr(s.blind_spot, "cell_difference", None) is not None:
        report = s.blind_spot
        flat = report.domain != "4d"
        pictures.append(_Picture(
            f"{s.name}: blind spot (difference seen blue, unseen orange)",
            lambda side: _cells_picture(blindspot_image(report)[::-1], side, flat), 2))
    return [head, _metrics_table(s), _blind_spot_html(s.blind_spot, s.name),
            *_gallery(pictures)]


def surface_html(s, opts: HtmlBudget | None = None) -> str:
    """The rich display of one :class:`~brdfdiff.results.SurfaceResult`."""
    return _render(_wrap(["<div><b>SurfaceResult</b></div>", _NOTE, *_surface_parts(s)]), opts)


def compare_html(result, opts: HtmlBudget | None = None) -> str:
    """The rich display of a :class:`~brdfdiff.results.CompareResult`: per surface the metrics
    (with the better direction), the blind-spot share and its warning, thumbnails of both
    renders, the result's difference maps and the blind-spot picture.

    Parameters
    ----------
    result : CompareResult
    opts : HtmlBudget, optional
        Default: :data:`options`.

    Returns
    -------
    str
        HTML of at most ``opts.max_bytes`` bytes (see the module docstring).
    """
    repro = result.reproducibility or {}
    facts = [f"region {repro['region']}" if "region" in repro else None,
             f"implementation {repro['implementation']}" if "implementation" in repro else None,
             f"blind-spot domain {repro['blind_spot']['domain']}"
             if "blind_spot" in repro else None,
             f"brdfdiff {repro['brdfdiff']}" if "brdfdiff" in repro else None]
    n = len(result.surfaces)
    head = [f"<div><b>CompareResult</b>: {n} surface{'s' if n != 1 else ''}"
            f" · {_e(' · '.join(f for f in facts if f))}</div>",
            _kv_table([("reference", f"<code>{_e(brdf_label(result.reference))}</code>"),
                       ("test", f"<code>{_e(brdf_label(result.test))}</code>")]),
            _NOTE]
    body = []
    for s in result.surfaces.values():
        body += _surface_parts(s)
    return _render(_wrap(head + body), opts)
