"""Rich displays in Jupyter: the ``_repr_html_`` of brdfdiff's results, reports, tables and BRDFs.

Evaluating a :class:`~brdfdiff.results.CompareResult` (or one of its
:class:`~brdfdiff.results.SurfaceResult`), the report of :func:`brdfdiff.check` /
:func:`brdfdiff.testing.assert_brdf_close` (:class:`~brdfdiff.gate.runner.GateReport`), a
direction table or view stack (:func:`brdfdiff.load_table`) or a BRDF
(:func:`brdfdiff.load_brdf`) as the last expression of a notebook cell shows it as HTML:

* a comparison: per surface, the metrics with the direction that is better, the share of the
  BRDF difference the surface sees (with the CLI's and the gate's warning below one half),
  thumbnails of both renders, of the difference maps the result holds (drawn as
  ``brdfdiff compare --maps`` and the HTTP service draw them, :func:`brdfdiff.maps.map_heatmap`)
  and of the blind-spot picture (:func:`brdfdiff.blindspot.blindspot_image`);
* a gate report: its verdict table (pair, surface, metric, value, limit, rule, status) and the
  images of failing cases when the run kept them;
* a table or a stack: its attributes and coverage figures (the unfolded onion-slice cells of
  HFM16 Fig. 10 and the isotropic cells, the layouts of :mod:`brdfdiff.precompute.plot`) and
  its mask;
* a BRDF: its description and two pictures computed from ``evaluate`` alone: a sphere under a
  point light seen from the light's side, and the luminance of ``f_r`` in the plane of
  incidence (log scale) for three incidence angles.

Pure rendering: every function here only builds strings (HTML with inline PNG images as
base64 ``data:`` URIs, :func:`brdfdiff.imageio.encode_png`); nothing is read or written.

Size
----
One display is at most :attr:`DisplayOptions.max_bytes` bytes of HTML (default 1 MB), so a
notebook stays small: thumbnails are first drawn with the longest side
:attr:`DisplayOptions.thumbnail_side`, then shrunk (down to
:attr:`DisplayOptions.min_thumbnail_side`), then images are left out, least useful first, and
the display says so.  The text is never cut, except the rows of a gate report's verdict table
beyond :attr:`DisplayOptions.max_rows` (failing and warning rows are kept first).  Change the
limits for the process with :func:`set_display`, or for a block with :func:`display_options`::

    import brdfdiff.notebook
    brdfdiff.notebook.set_display(max_bytes=4_000_000, thumbnail_side=480)
    with brdfdiff.notebook.display_options(max_bytes=200_000):
        display(result)
"""

from __future__ import annotations

import base64
import contextlib
import html
import json
import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .reprs import num, percent

__all__ = [
    "DisplayOptions",
    "options",
    "set_display",
    "display_options",
    "compare_html",
    "surface_html",
    "gate_html",
    "table_html",
    "brdf_html",
    "batch_html",
    "metric_plot_image",
    "metric_direction",
    "brdf_label",
    "sphere_image",
    "incidence_plane_image",
]


# --------------------------------------------------------------------------------- options
@dataclass
class DisplayOptions:
    """The limits of every rich display (change them with :func:`set_display`).

    Attributes
    ----------
    max_bytes : int
        Largest size of one display's HTML, in bytes (default 1,000,000).
    thumbnail_side : int
        Longest side in pixels of an image thumbnail before any shrinking (default 256).
    min_thumbnail_side : int
        Thumbnails are not shrunk below this; images are left out instead (default 48).
    max_rows : int
        Most rows of a gate report's verdict table (default 200).
    """

    max_bytes: int = 1_000_000
    thumbnail_side: int = 256
    min_thumbnail_side: int = 48
    max_rows: int = 200


#: The options in force (module-wide; :func:`set_display` changes them).
options = DisplayOptions()

_MINIMUM = {"max_bytes": 1, "thumbnail_side": 8, "min_thumbnail_side": 8, "max_rows": 1}


def set_display(*, max_bytes: int | None = None, thumbnail_side: int | None = None,
                min_thumbnail_side: int | None = None,
                max_rows: int | None = None) -> DisplayOptions:
    """Change the limits of the rich displays (those not given stay as they are).

    Parameters
    ----------
    max_bytes : int, optional
        Largest HTML size of one display, bytes (>= 1).
    thumbnail_side : int, optional
        Longest side of a thumbnail before shrinking, pixels (>= 8).
    min_thumbnail_side : int, optional
        Smallest thumbnail side the shrinking goes to, pixels (>= 8).
    max_rows : int, optional
        Most rows of a gate report's verdict table (>= 1).

    Returns
    -------
    DisplayOptions
        A copy of the options as they were before the call (pass its fields back to restore).

    Raises
    ------
    brdfdiff.errors.InvalidInput
        A value that is not an integer at or above its minimum (the message names it).
    """
    from brdfdiff.errors import InvalidInput

    given = {"max_bytes": max_bytes, "thumbnail_side": thumbnail_side,
             "min_thumbnail_side": min_thumbnail_side, "max_rows": max_rows}
    for key, value in given.items():
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise InvalidInput(f"{key}: expected an integer, got {type(value).__name__}")
        if value < _MINIMUM[key]:
            raise InvalidInput(f"{key}: expected >= {_MINIMUM[key]}, got {value}")
    before = replace(options)
    for key, value in given.items():
        if value is not None:
            setattr(options, key, int(value))
    return before


@contextlib.contextmanager
def display_options(**limits):
    """:func:`set_display` for the duration of a ``with`` block, then the previous options."""
    before = set_display(**limits)
    try:
        yield options
    finally:
        for f in fields(DisplayOptions):
            setattr(options, f.name, getattr(before, f.name))


# ------------------------------------------------------------------------------- helpers
def _e(value) -> str:
    """HTML-escaped text (quotes too: safe in attributes)."""
    return html.escape(str(value), quote=True)


def _num(value) -> str:
    """A number as the CLI prints it (:func:`brdfdiff.reprs.num`), ``–`` for None."""
    return num(value, missing="–")


def _percent(value) -> str:
    return percent(value, missing="–")


def metric_direction(key: str) -> str | None:
    """``"lower"`` or ``"higher"`` is better for a metric value name (``delta_e2000_p95``
    counts as ``delta_e2000``): the gate's :func:`brdfdiff.gate.rules.direction`; None for a
    name it does not know."""
    from brdfdiff.errors import InvalidInput
    from brdfdiff.gate.rules import direction

    try:
        return direction(key)
    except InvalidInput:
        return None


_BETTER = {"lower": "lower ↓", "higher": "higher ↑"}

_CSS = (
    ".brdfdiff-repr{font-family:system-ui,sans-serif;font-size:13px;line-height:1.35}"
    ".brdfdiff-repr table{border-collapse:collapse;margin:.3em 0}"
    ".brdfdiff-repr td,.brdfdiff-repr th{border:1px solid #c8c8c8;padding:.15em .55em;"
    "text-align:left;vertical-align:top}"
    ".brdfdiff-repr td.num{text-align:right;font-variant-numeric:tabular-nums}"
    ".brdfdiff-repr .pass{color:#1a7f37}.brdfdiff-repr .warn{color:#9a6700;font-weight:bold}"
    ".brdfdiff-repr .fail{color:#cf222e;font-weight:bold}"
    ".brdfdiff-repr .note{color:#666;font-style:italic}"
    ".brdfdiff-repr figure{display:inline-block;margin:.25em .4em .25em 0;vertical-align:top}"
    ".brdfdiff-repr figcaption{font-size:85%;text-align:center}"
    ".brdfdiff-repr img{image-rendering:pixelated;border:1px solid #ddd}"
    ".brdfdiff-repr h4{margin:.8em 0 .2em 0}"
)


def _ceil_div(a: int, b: int) -> int:
    return -(-a // b)


def _factor(shape, side: int) -> int:
    """The integer reduction that brings the longest side of ``shape`` to at most ``side``."""
    return max(1, _ceil_div(max(shape[0], shape[1]), max(1, side)))


def _area(img: np.ndarray, k: int) -> np.ndarray:
    """Mean over k x k blocks (rows and columns beyond a whole block are dropped)."""
    img = np.asarray(img, np.float32)
    if k <= 1:
        return img
    h, w = (img.shape[0] // k) * k, (img.shape[1] // k) * k
    if h == 0 or w == 0:  # smaller than one block: one pixel of its mean
        return img.mean(axis=(0, 1), keepdims=True)
    a = img[:h, :w]
    rows = a[0::k].copy()  # strided sums: about 8 times faster than a 4-axis mean
    for i in range(1, k):
        rows += a[i::k]
    out = rows[:, 0::k].copy()
    for i in range(1, k):
        out += rows[:, i::k]
    out *= np.float32(1.0 / (k * k))
    return out


def _thumb_display(display: np.ndarray, side: int) -> np.ndarray:
    """uint8 thumbnail of a display-encoded image (float in [0, 1], or uint8)."""
    from brdfdiff.display import quantize_uint8

    arr = np.asarray(display)
    scale = 255.0 if arr.dtype == np.uint8 else 1.0
    small = _area(arr, _factor(arr.shape, side))
    return quantize_uint8(small / np.float32(scale))


def _thumb_map(name: str, values: np.ndarray, side: int) -> np.ndarray:
    """The heat map of difference map ``name`` at thumbnail size (brdfdiff.maps.map_heatmap)."""
    from brdfdiff.maps import map_heatmap

    m = np.asarray(values, np.float32)
    finite = np.isfinite(m)
    lo, hi = (float(m[finite].min()), float(m[finite].max())) if finite.any() else (0.0, 0.0)
    if not finite.all():  # map_heatmap draws finite maps: non-finite pixels as the extremes
        m = np.nan_to_num(m, nan=lo, posinf=hi, neginf=lo)
    # the colour range of the full map (the full-size PNG's), not of its block averages
    return map_heatmap(name, _area(m, _factor(m.shape, side)), data_range=(lo, hi))


def _cells_scale(shape, side: int) -> int:
    """Nearest-neighbour enlargement of a cell picture (169 columns) for a thumbnail side:
    a third larger than the side, whole cells only (1 when it has to be shrunk)."""
    return max(1, (side * 4 // 3) // max(shape[0], shape[1]))


def _cells_picture(rgb: np.ndarray, side: int, flat: bool) -> np.ndarray:
    """A uint8 picture of cells (one pixel each), enlarged by whole pixels or reduced by
    taking every k-th cell; a ``flat`` picture (13 rows) gets 4 times more rows per cell."""
    rgb = np.asarray(rgb, np.uint8)
    if max(rgb.shape[:2]) > side * 4 // 3:
        k = _ceil_div(max(rgb.shape[:2]), max(1, side * 4 // 3))
        rgb = rgb[::1 if flat else k, ::k]
        return np.repeat(rgb, 2, axis=0) if flat else rgb
    s = _cells_scale(rgb.shape, side)
    return np.repeat(np.repeat(rgb, s * (4 if flat else 1), axis=0), s, axis=1)


def _log_counts_rgb(counts: np.ndarray) -> np.ndarray:
    """Counts as viridis of log(1 + count) (the colours of ``plot_table``); empty cells dark
    grey, so that "not seen" stands apart from "seen rarely"."""
    from matplotlib import colormaps  # the colormap registry needs no backend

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


# --------------------------------------------------------------------- pictures and budget
class _Picture:
    """An image of a display: drawn on demand at a thumbnail side, encoded once per side.

    ``priority``: when images must be left out, the lowest priority goes first (the later
    one of equal priority first).
    """

    __slots__ = ("caption", "make", "priority", "_cache")

    def __init__(self, caption: str, make, priority: int):
        self.caption = caption
        self.make = make
        self.priority = priority
        self._cache: dict = {}

    def figure(self, side: int) -> str:
        if side not in self._cache:
            from brdfdiff.errors import InvalidInput
            from brdfdiff.imageio import encode_png

            try:
                arr = np.ascontiguousarray(self.make(side), np.uint8)
            except InvalidInput as exc:  # e.g. a user BRDF's non-finite values at some angle
                self._cache[side] = (f'<p class="fail">No picture ({_e(self.caption)}): '
                                     f"{_e(exc)}</p>")
                return self._cache[side]
            uri = "data:image/png;base64," + base64.b64encode(encode_png(arr)).decode("ascii")
            self._cache[side] = (f'<figure style="max-width:{arr.shape[1] + 4}px">'
                                 f'<img src="{uri}" width="{arr.shape[1]}" '
                                 f'height="{arr.shape[0]}" alt="{_e(self.caption)}">'
                                 f"<figcaption>{_e(self.caption)}</figcaption></figure>")
        return self._cache[side]


class _Note:
    """Where the display says what the byte budget left out."""


_NOTE = _Note()


def _budget_note(side: int, dropped: int, total: int, opts: DisplayOptions,
                 text_over: bool) -> str:
    parts = []
    if side < opts.thumbnail_side:
        parts.append(f"thumbnails shrunk to {side} px (longest side)")
    if dropped:
        parts.append(f"{dropped} of {total} image(s) left out")
    if not parts:
        return ""
    text = (" and ".join(parts) + f" to keep this display within {opts.max_bytes:,} bytes "
            "(brdfdiff.notebook.set_display(max_bytes=..., thumbnail_side=...) changes that)")
    if text_over:
        text += "; the text alone is over that size"
    return f'<p class="note">{_e(text[0].upper() + text[1:])}.</p>'


def _render(parts: list, opts: DisplayOptions | None = None) -> str:
    """Join ``parts`` (HTML strings, :class:`_Picture` and the note marker) into one display
    of at most ``opts.max_bytes`` bytes: shrink the thumbnails, then leave images out."""
    opts = opts or options
    pictures = [p for p in parts if isinstance(p, _Picture)]
    limit = opts.max_bytes
    floor = min(opts.min_thumbnail_side, opts.thumbnail_side)

    def build(side: int, dropped: set) -> str:
        text_over = False
        if dropped and len(dropped) == len(pictures):  # nothing left to drop
            bare = "".join(p for p in parts if isinstance(p, str))
            text_over = len(bare.encode()) > limit
        note = _budget_note(side, len(dropped), len(pictures), opts, text_over)
        out = []
        for p in parts:
            if isinstance(p, _Picture):
                if id(p) not in dropped:
                    out.append(p.figure(side))
            elif p is _NOTE:
                out.append(note)
            else:
                out.append(p)
        return "".join(out)

    side = opts.thumbnail_side
    dropped: set = set()
    doc = build(side, dropped)
    size = len(doc.encode())
    for _ in range(8):  # shrink: pixels scale with the square of the side
        if size <= limit or side <= floor or not pictures:
            break
        image_bytes = sum(len(p.figure(side)) for p in pictures)
        room = limit - (size - image_bytes) - 400  # the note
        ratio = max(room, 0) / max(image_bytes, 1)
        side = max(floor, min(int(side * math.sqrt(ratio) * 0.95), int(side * 0.85)))
        doc = build(side, dropped)
        size = len(doc.encode())
    order = sorted(range(len(pictures)), key=lambda i: (pictures[i].priority, -i))
    for i in order:  # leave images out, least useful first
        if size <= limit:
            break
        dropped.add(id(pictures[i]))
        doc = build(side, dropped)
        size = len(doc.encode())
    return doc


def _wrap(body: list) -> list:
    return [f'<div class="brdfdiff-repr"><style>{_CSS}</style>', *body, "</div>"]


def _gallery(pictures: list) -> list:
    if not pictures:
        return []
    return ["<div>", *pictures, "</div>"]


def _kv_table(rows) -> str:
    """A two-column table of (name, value) rows; values already HTML."""
    body = "".join(f"<tr><th>{_e(k)}</th><td>{v}</td></tr>" for k, v in rows)
    return f"<table>{body}</table>"


def _details(summary: str, obj) -> str:
    text = json.dumps(obj, indent=1, sort_keys=True, default=str)
    return f"<details><summary>{_e(summary)}</summary><pre>{_e(text)}</pre></details>"


# ------------------------------------------------------------------------------ BRDF labels
def _value_text(v) -> str:
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value_text(x) for x in v) + "]"
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, int | float | np.number):
        return _num(v)
    return str(v)


def brdf_label(desc: dict | None) -> str:
    """A one-line name of a BRDF from its :meth:`~brdfdiff.brdf.BRDF.describe` record (plain
    text, not escaped): ``ggx(alpha_x=0.2, alpha_y=0.2, f0=[0.04, 0.04, 0.04])``,
    ``merl file gold.binary``, ``user BRDF decoder``."""
    if not isinstance(desc, dict):
        return str(desc)
    kind = desc.get("type", desc.get("kind"))
    if kind == "analytic":
        params = ", ".join(f"{k}={_value_text(v)}" for k, v in desc.get("params", {}).items())
        return f"{desc.get('model', '?')}({params})"
    if kind == "sum":
        return " + ".join(brdf_label(lobe) for lobe in desc.get("lobes", []))
    if kind == "measured":
        return f"{desc.get('format', 'measured')} file {desc.get('file', '?')}"
    if kind == "user":
        return f"user BRDF {desc.get('name', '?')}"
    if "name" in desc:
        return str(desc["name"])
    return json.dumps(desc, sort_keys=True, default=str)


# ------------------------------------------------------------------------------- comparing
def _blind_spot_html(report, surface: str) -> str:
    """The blind-spot paragraph of a surface, with the CLI's and the gate's warning."""
    from brdfdiff.gate.config import DEFAULT_WARN_VISIBLE_FRACTION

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
        from brdfdiff.blindspot import blindspot_image

        report = s.blind_spot
        flat = report.domain != "4d"
        pictures.append(_Picture(
            f"{s.name}: blind spot (difference seen blue, unseen orange)",
            lambda side: _cells_picture(blindspot_image(report)[::-1], side, flat), 2))
    return [head, _metrics_table(s), _blind_spot_html(s.blind_spot, s.name),
            *_gallery(pictures)]


def surface_html(s, opts: DisplayOptions | None = None) -> str:
    """The rich display of one :class:`~brdfdiff.results.SurfaceResult`."""
    return _render(_wrap(["<div><b>SurfaceResult</b></div>", _NOTE, *_surface_parts(s)]), opts)


def compare_html(result, opts: DisplayOptions | None = None) -> str:
    """The rich display of a :class:`~brdfdiff.results.CompareResult`: per surface the metrics
    (with the better direction), the blind-spot share and its warning, thumbnails of both
    renders, the result's difference maps and the blind-spot picture.

    Parameters
    ----------
    result : CompareResult
    opts : DisplayOptions, optional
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


# ------------------------------------------------------------------------------------ gate
def _check_status(check) -> str:
    return "pass" if check.passed else check.severity


def gate_html(report, opts: DisplayOptions | None = None) -> str:
    """The rich display of a :class:`~brdfdiff.gate.runner.GateReport`: its verdict, the table
    of every check (pair, surface, metric, value, limit, rule, status) and the images of the
    failing cases the run kept (``want_images``)."""
    opts = opts or options
    c = report.counts()
    status = report.status
    head = [f'<div><b>brdfdiff check</b>: <span class="{_e(status)}">{_e(status.upper())}</span>'
            f" · {c['total']} case(s): {c['pass']} passed, {c['warn']} warned, {c['fail']} "
            f"failed in {report.seconds:.1f} s ({report.workers} worker(s)) · exit code "
            f"{report.exit_code}" + (" (no_fail)" if report.no_fail and c["fail"] else "")
            + "</div>"]
    pairs = [(p.pair.name, f"<code>{_e(p.pair.reference_label)}</code> vs "
                           f"<code>{_e(p.pair.test_label)}</code>") for p in report.pairs]
    head.append(_kv_table(pairs))
    head.append(_NOTE)
    rows = []  # (keep first?, html)
    for p, s in report.cases():
        if not s.checks:
            rows.append((s.status != "pass",
                         f"<tr><td>{_e(p.pair.name)}</td><td>{_e(s.surface)}</td>"
                         f'<td colspan="4" class="note">no rule</td>'
                         f'<td class="{_e(s.status)}">{_e(s.status)}</td></tr>'))
        for chk in s.checks:
            st = _check_status(chk)
            rows.append((st != "pass",
                         f'<tr title="{_e(chk.message)}"><td>{_e(p.pair.name)}</td>'
                         f"<td>{_e(s.surface)}</td><td>{_e(chk.metric)}</td>"
                         f'<td class="num">{_e(_num(chk.value))}</td>'
                         f'<td class="num">{_e(_num(chk.threshold))}</td>'
                         f'<td>{_e(chk.rule)}</td><td class="{_e(st)}">{_e(st)}</td></tr>'))
    keep = set()
    for want in (True, False):  # failing and warning rows first, then passing ones
        for i, (bad, _) in enumerate(rows):
            if bad == want and len(keep) < opts.max_rows:
                keep.add(i)
    table = ("<table><thead><tr><th>pair</th><th>surface</th><th>metric</th><th>value</th>"
             "<th>limit</th><th>rule</th><th>status</th></tr></thead><tbody>"
             + "".join(r for i, (_, r) in enumerate(rows) if i in keep) + "</tbody></table>")
    body = [table]
    if len(keep) < len(rows):
        body.append(f'<p class="note">{len(rows) - len(keep)} of {len(rows)} rows not shown '
                    f"(passing rows first; brdfdiff.notebook.set_display(max_rows=...)).</p>")
    for p, s in report.cases():
        im = s.images
        if s.status != "fail" or not im:
            continue
        body.append(f"<h4>{_e(p.pair.name)}: {_e(s.surface)} (fail)</h4>")
        body.append("<ul>" + "".join(f"<li>{_e(x.message)}</li>" for x in s.failures)
                    + "</ul>")
        label = f"{p.pair.name} {s.surface}"
        pics = [_Picture(f"{label}: reference",
                         lambda side, a=im["reference_display"]: _thumb_display(a, side), 3),
                _Picture(f"{label}: test",
                         lambda side, a=im["test_display"]: _thumb_display(a, side), 3)]
        for name, values in im.get("maps", {}).items():
            pics.append(_Picture(f"{label}: {name} map",
                                 lambda side, n=name, v=values: _thumb_map(n, v, side), 1))
        body += _gallery(pics)
    return _render(_wrap(head + body), opts)


# ---------------------------------------------------------------------------------- tables
def _coverage_pictures(name: str, data: dict) -> list:
    from brdfdiff.precompute.plot import unfold_iso, unfold_onion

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


def table_html(table, opts: DisplayOptions | None = None) -> str:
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


# ------------------------------------------------------------------------------------ BRDFs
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
    from brdfdiff.brdf.base import planar_values
    from brdfdiff.display import encode_scaled, exposure_scale, quantize_uint8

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
    from PIL import Image, ImageDraw

    from brdfdiff.brdf.base import planar_values
    from brdfdiff.display import REC709_LUMA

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


def brdf_html(brdf, opts: DisplayOptions | None = None) -> str:
    """The rich display of a BRDF: its description and isotropy, a sphere render and its
    incidence-plane curves (both computed from ``evaluate`` alone; a BRDF whose evaluation
    fails with bad input gets the error in words instead)."""
    from brdfdiff.errors import InvalidInput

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
        from brdfdiff.brdf.base import planar_values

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


# ------------------------------------------------------------------------------------ batch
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


def batch_html(batch, opts: DisplayOptions | None = None) -> str:
    """The rich display of a :class:`~brdfdiff.batch.BatchResult`: the reference, a table
    with one row per test and surface (a small thumbnail of the test's render, the metrics,
    visible_fraction, with the better direction in the header) and a plot of each metric
    across the tests, in order (:func:`metric_plot_image`).

    Thumbnails are a quarter of :attr:`DisplayOptions.thumbnail_side` (at least 16 px) and
    are left out before the plot when the byte budget is short; rows beyond
    :attr:`DisplayOptions.max_rows` are not shown (the display says so).

    Parameters
    ----------
    batch : BatchResult
    opts : DisplayOptions, optional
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
