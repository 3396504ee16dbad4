"""The rich display of a direction table or a view stack: its attributes, the coverage
figures (the unfolded onion-slice cells of HFM16 Fig. 10 and the isotropic cells, the layouts
of :func:`brdfdiff.precompute.coverage.unfold_onion` and
:func:`~brdfdiff.precompute.coverage.unfold_iso`) and its mask.
"""

from __future__ import annotations

import math

import numpy as np

from brdfdiff.precompute.coverage import unfold_iso, unfold_onion

from .html import (
    _NOTE,
    HtmlBudget,
    _cells_picture,
    _details,
    _e,
    _factor,
    _gallery,
    _kv_table,
    _num,
    _percent,
    _Picture,
    _render,
    _wrap,
)

__all__ = ["table_html"]


def _log_counts_rgb(counts: np.ndarray) -> np.ndarray:
    """Counts as viridis of log(1 + count) (the colours of ``plot_table``); empty cells dark
    grey, so that "not seen" stands apart from "seen rarely"."""
    # deferred: matplotlib loads only when a table's coverage is drawn (the colormap registry
    # needs no backend)
    from matplotlib import colormaps

    c = np.asarray(counts, np.float64)
    top = float(c.max()) if c.size else 0.0
    v = np.log1p(c) / math.log1p(top) if top > 0 else np.zeros_like(c)
    lut = (colormaps["viridis"](np.linspace(0, 1, 256))[:, :3] * 255).round().astype(np.uint8)
    rgb = lut[np.clip((v * 255).round(), 0, 255).astype(np.int64)]
    rgb[c <= 0] = (40, 40, 40)
    return rgb


#: Colours of the mask values (those of ``brdfdiff.precompute.plot.plot_table``): background,
#: lit, shadowed by the surface, facing away.
_MASK_RGB = np.array([[0, 0, 0], [242, 209, 107], [59, 91, 219], [201, 42, 42]], np.uint8)


def _mask_picture(mask: np.ndarray, side: int) -> np.ndarray:
    m = np.asarray(mask)
    k = _factor(m.shape, side)
    return _MASK_RGB[np.clip(m[::k, ::k], 0, 3).astype(np.int64)]


# ---------------------------------------------------------------------------------- tables
def _coverage_pictures(name: str, data: dict) -> list:
    pics = []
    onion = data.get("onion_histogram")
    if onion is not None:
        rgb = _log_counts_rgb(unfold_onion(np.asarray(onion, np.float64)))
        pics.append(_Picture(f"{name}: onion-slice coverage",
                             lambda side: _cells_picture(rgb[::-1], side, False), 3))
    iso = data.get("iso_histogram")
    if iso is not None:
        rgb_iso = _log_counts_rgb(unfold_iso(np.asarray(iso, np.float64)))
        pics.append(_Picture(f"{name}: isotropic coverage",
                             lambda side: _cells_picture(rgb_iso[::-1], side, True), 2))
    mask = data.get("mask")
    if mask is not None:
        pics.append(_Picture(f"{name}: mask", lambda side: _mask_picture(mask, side), 1))
    return pics


_TABLE_LEGEND = (
    "Cells seen by lit pixels, brighter for more pixels (log scale), never seen dark grey. "
    "Onion-slice cells (HFM16 Fig. 10): 13 × 13 blocks of beta_i (across) and alpha_i (up), "
    "each holding beta_v (across) × alpha_v (up). Isotropic cells: 13 blocks of "
    "|phi_i − phi_o| from 0 to 180°, each holding theta_hi (across, 0–90°) × theta_lo (up). "
    "Mask: lit yellow, shadowed by the surface blue, facing away red, background black.")


def _pixel_counts(mask) -> str:
    m = np.asarray(mask)
    names = ("background", "lit", "shadowed", "facing away")
    return ", ".join(f"{int(np.count_nonzero(m == k)):,} {n}" for k, n in enumerate(names))


def table_html(table, opts: HtmlBudget | None = None) -> str:
    """The rich display of a direction table (:class:`~brdfdiff.tables.schema.LoadedTable`)
    or a view stack (:class:`~brdfdiff.tables.stackfile.StackTable`): attributes, coverage
    figures (onion-slice and isotropic cells) and the mask."""
    a = table.attrs
    views = getattr(table, "views", None)
    kind = "StackTable" if views is not None else "LoadedTable"
    rows = [("name", _e(table.name)), ("surface", _e(a.get("surface", "?"))),
            ("size", _e(f"{table.width}×{table.height}"
                        + (f" per view, {len(views)} views" if views is not None else "")))]
    union = " (union of the views)" if views is not None else ""
    rows += [("coverage_4d", _e(_percent(a.get("coverage_4d")) + " of the 13^4 onion cells"
                                + union)),
             ("coverage_iso", _e(_percent(a.get("coverage_iso")) + " of the 1,183 isotropic "
                                 "cells" + union)),
             ("dark_fraction", _e(_num(a.get("dark_fraction"))
                                  + (" (mean over the views)" if views is not None else "")))]
    mask = table.data.get("mask") if views is None else None
    if mask is not None:
        rows.append(("pixels", _e(_pixel_counts(mask))))
    for key in ("tangent_field", "renderer_version", "schema_version", "recipe_digest"):
        if key in a:
            rows.append((key, _e(a[key])))
    rows += [("content digest", _e(table.digest)), ("file", _e(table.path))]
    body = [f"<div><b>{kind}</b> {_e(table.name)}</div>", _NOTE, _kv_table(rows)]
    if views is not None:
        vrows = "".join(
            f'<tr><td class="num">{k}</td>'
            f'<td class="num">{_e(_percent(v.attrs.get("coverage_4d")))}</td>'
            f'<td class="num">{_e(_percent(v.attrs.get("coverage_iso")))}</td>'
            f'<td class="num">{_e(_num(v.attrs.get("dark_fraction")))}</td>'
            f"<td>{_e(_pixel_counts(v.data['mask']))}</td></tr>" for k, v in enumerate(views))
        body.append("<table><thead><tr><th>view</th><th>coverage_4d</th><th>coverage_iso</th>"
                    f"<th>dark_fraction</th><th>pixels</th></tr></thead><tbody>{vrows}"
                    "</tbody></table>")
    extra = {k: a[k] for k in ("camera", "light", "scene", "surface_params") if k in a}
    if extra:
        body.append(_details("camera, light, scene", extra))
    recipe = a.get("recipe") if views is None else [v.attrs.get("recipe") for v in views]
    if recipe:
        body.append(_details("recipe", recipe))
    body += _gallery(_coverage_pictures(table.name, table.data))
    body.append(f'<p class="note">{_e(_TABLE_LEGEND)}</p>')
    return _render(_wrap(body), opts)


