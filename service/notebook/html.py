"""The floor of every rich display: the HTML byte budget and its options, escaping, the number
formats of the tables, pictures as inline PNG, and the page pieces (tables, galleries, CSS).

Each display (:mod:`brdfdiff.notebook.results`, :mod:`~brdfdiff.notebook.gate`,
:mod:`~brdfdiff.notebook.tables`, :mod:`~brdfdiff.notebook.batch`,
:func:`brdfdiff.brdf.preview.brdf_html`) builds a list of parts (HTML strings, :class:`_Picture` and
the :data:`_NOTE` marker) and hands it to :func:`_render`, which keeps it within
:attr:`HtmlBudget.max_bytes`: thumbnails are first drawn with the longest side
:attr:`HtmlBudget.thumbnail_side`, then shrunk (down to
:attr:`HtmlBudget.min_thumbnail_side`), then images are left out, least useful first, and
the display says so.  Pure rendering: strings only, nothing is read or written.

This module also holds :func:`brdf_label`, the one-line text label of a BRDF's
:meth:`~brdfdiff.brdf.BRDF.describe` record, which the text ``repr`` of BRDFs, results and
batches shares with the displays.
"""

from __future__ import annotations

import base64
import contextlib
import html
import json
import math
from dataclasses import dataclass, fields, replace

import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.imageio import encode_png
from brdfdiff.reprs import num, percent

__all__ = [
    "HtmlBudget",
    "options",
    "set_display",
    "display_options",
    "brdf_label",
]


# --------------------------------------------------------------------------------- options
@dataclass
class HtmlBudget:
    """The HTML budget of every rich display: its limits (change them with
    :func:`set_display`; not the exposure and display transform of the renders, which is
    :class:`brdfdiff.display.DisplaySettings`).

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
options = HtmlBudget()

_MINIMUM = {"max_bytes": 1, "thumbnail_side": 8, "min_thumbnail_side": 8, "max_rows": 1}


def set_display(*, max_bytes: int | None = None, thumbnail_side: int | None = None,
                min_thumbnail_side: int | None = None,
                max_rows: int | None = None) -> HtmlBudget:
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
    HtmlBudget
        A copy of the options as they were before the call (pass its fields back to restore).

    Raises
    ------
    brdfdiff.errors.InvalidInput
        A value that is not an integer at or above its minimum (the message names it).
    """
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
        for f in fields(HtmlBudget):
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


def _budget_note(side: int, dropped: int, total: int, opts: HtmlBudget,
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


def _render(parts: list, opts: HtmlBudget | None = None) -> str:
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

