"""The rich display of a :class:`~brdfdiff.batch.BatchResult`: the reference, one table row
per test and surface (a small thumbnail of the test's render, the metrics, visible_fraction)
and a plot of each metric across the tests (:func:`metric_plot_image`, matplotlib's Agg
canvas)."""

from __future__ import annotations

import math

import numpy as np

from .html import (
    _NOTE,
    HtmlBudget,
    _ceil_div,
    _e,
    _gallery,
    _kv_table,
    _num,
    _Picture,
    _render,
    _wrap,
    brdf_label,
    options,
)
from .results import _BETTER, _thumb_display, metric_direction

__all__ = ["batch_html", "metric_plot_image"]


def metric_plot_image(batch, side: int) -> np.ndarray:
    """Each metric of a :class:`~brdfdiff.batch.BatchResult` (and ``visible_fraction``, when
    any surface has a blind-spot report) against the test index, one panel per metric, one
    line per surface, drawn with matplotlib's Agg canvas (no pyplot: nothing of matplotlib's
    global state changes).

    Parameters
    ----------
    batch : BatchResult
    side : int
        The thumbnail side: each panel is about ``side`` pixels wide, three panels a row.

    Returns
    -------
    ndarray of shape (H, W, 3), uint8
    """
    # deferred: matplotlib loads only when a batch's plot is drawn
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    records = batch.to_records()
    keys = list(batch.metrics)
    if any(r["visible_fraction"] is not None for r in records):
        keys.append("visible_fraction")
    keys = keys or ["visible_fraction"]
    surfaces = list(dict.fromkeys(r["surface"] for r in records))
    cols = min(3, len(keys))
    nrows = _ceil_div(len(keys), cols)
    dpi = 100
    width = max(1.6, cols * max(side, 48) * 1.25 / dpi)
    height = max(1.2, nrows * max(side, 48) * 0.9 / dpi)
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    small = side < 160
    for k, key in enumerate(keys):
        ax = fig.add_subplot(nrows, cols, k + 1)
        for j, name in enumerate(surfaces):  # one colour per surface in every panel
            pts = [(r["index"], r[key]) for r in records
                   if r["surface"] == name and r[key] is not None and math.isfinite(r[key])]
            xs, ys = zip(*pts, strict=True) if pts else ((), ())
            ax.plot(xs, ys, marker="o", markersize=2 if small else 3, linewidth=1,
                    label=name, color=f"C{j % 10}")
        better = _BETTER.get(metric_direction(key), "") if key != "visible_fraction" \
            else "higher ↑"
        ax.set_title(f"{key} ({better})" if better and not small else key,
                     fontsize=6 if small else 8)
        ax.tick_params(labelsize=5 if small else 7)
        ax.xaxis.get_major_locator().set_params(integer=True)
        if k // cols == nrows - 1 and not small:
            ax.set_xlabel("test #", fontsize=7)
        if len(surfaces) > 1 and k == 0:
            ax.legend(fontsize=5 if small else 6)
    fig.tight_layout(pad=0.4)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()


def batch_html(batch, opts: HtmlBudget | None = None) -> str:
    """The rich display of a :class:`~brdfdiff.batch.BatchResult`: the reference, a table
    with one row per test and surface (a small thumbnail of the test's render, the metrics,
    visible_fraction, with the better direction in the header) and a plot of each metric
    across the tests, in order (:func:`metric_plot_image`).

    Thumbnails are a quarter of :attr:`HtmlBudget.thumbnail_side` (at least 16 px) and
    are left out before the plot when the byte budget is short; rows beyond
    :attr:`HtmlBudget.max_rows` are not shown (the display says so).

    Parameters
    ----------
    batch : BatchResult
    opts : HtmlBudget, optional
        Default: :data:`options`.

    Returns
    -------
    str
        HTML of at most ``opts.max_bytes`` bytes (see the module docstring).
    """
    opts = opts or options
    records = batch.to_records()
    n = len(batch.results)
    surfaces = list(dict.fromkeys(r["surface"] for r in records))
    head = [f"<div><b>BatchResult</b>: {n} test{'s' if n != 1 else ''} × {len(surfaces)} "
            f"surface{'s' if len(surfaces) != 1 else ''}</div>",
            _kv_table([("reference", f"<code>{_e(brdf_label(batch.reference))}</code>")]),
            _NOTE]
    cols = [*batch.metrics, "visible_fraction"]
    th = "".join(f"<th>{_e(c)}<br><small>{_e(_BETTER.get(metric_direction(c), ''))}</small>"
                 f"</th>" if c != "visible_fraction" else
                 f"<th>{_e(c)}<br><small>{_e(_BETTER['higher'])}</small></th>" for c in cols)
    table = ["<table><thead><tr><th>#</th><th>test</th><th>render</th><th>surface</th>"
             f"{th}</tr></thead><tbody>"]
    shown = records[:opts.max_rows]
    for r in shown:
        s = batch.results[r["index"]].surfaces[r["surface"]]
        pic = _Picture(f"{r['index']}: {r['surface']} test",
                       lambda side, a=s.test_display: _thumb_display(a, max(16, side // 4)), 1)
        cells = "".join(f'<td class="num">{_e(_num(r[c]))}</td>' for c in cols)
        table += [f'<tr><td class="num">{r["index"]}</td><td><code>{_e(r["test"])}</code>'
                  "</td><td>", pic, f"</td><td>{_e(r['surface'])}</td>{cells}</tr>"]
    table.append("</tbody></table>")
    if len(shown) < len(records):
        table.append(f'<p class="note">{len(records) - len(shown)} of {len(records)} rows not '
                     "shown (brdfdiff.notebook.set_display(max_rows=...); all of them: "
                     "to_records(), to_csv()).</p>")
    plot = [] if not records else _gallery([_Picture(
        "each metric across the tests (x: test #, one line per surface)",
        lambda side: metric_plot_image(batch, side), 3)])
    return _render(_wrap(head + table + plot), opts)
