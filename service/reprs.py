"""Short plain-text forms of brdfdiff's objects: what ``repr()``, ``print`` in a log and
IPython's ``text/plain`` display show.

Each form is at most :data:`MAX_LINES` lines of at most about :data:`WIDTH` characters: what
the object is and its headline figures (a comparison's metrics per surface, a table's size and
coverage, a gate run's verdict).  The full record stays in ``to_json()`` and in the HTML
display (``_repr_html_``, :mod:`brdfdiff.notebook`).

Importing this module is cheap (no numpy, no engine).
"""

from __future__ import annotations

import math

__all__ = ["MAX_LINES", "WIDTH", "ShortRepr", "num", "percent", "clip", "block",
           "surface_line", "HEADLINE_METRICS"]

#: Most lines of a short form.
MAX_LINES = 10
#: Longest line of a short form (longer text is cut with ``…``).
WIDTH = 100
#: The metrics a one-line summary of a surface prefers, in this order (when computed).
HEADLINE_METRICS = ("delta_e2000", "ssim", "flip")


def num(value, missing: str = "n/a") -> str:
    """A number as the CLI prints it: 4 significant digits, ``inf``/``nan`` as words,
    ``missing`` for None (the notebook's tables show ``–``).

    Parameters
    ----------
    value : float, int, str or None
    missing : str
        What None reads as.

    Returns
    -------
    str
    """
    if value is None:
        return missing
    if isinstance(value, str):
        return value
    try:
        v = float(value)
    except (TypeError, ValueError):  # not a number: shown as text
        return str(value)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v + 0.0:.4g}"  # + 0.0: no "-0"


def percent(value, missing: str = "n/a") -> str:
    """A share in [0, 1] as a percentage with one decimal (``"37.6 %"``), ``missing`` for
    None."""
    return missing if value is None else f"{100.0 * float(value):.1f} %"


def clip(text, width: int = WIDTH) -> str:
    """``text`` on one line of at most ``width`` characters (cut with ``…``).

    Parameters
    ----------
    text : object
        Converted with :class:`str`; line breaks and tabs become spaces.
    width : int

    Returns
    -------
    str
    """
    s = str(text).replace("\r\n", " ").replace("\n", " ").replace("\r", " ").replace("\t", " ")
    return s if len(s) <= width else s[: max(width - 1, 0)] + "…"


def block(head: str, rows, more: str = "more") -> str:
    """A head line and indented rows, cut to :data:`MAX_LINES` lines.

    Parameters
    ----------
    head : str
        The first line (what the object is).
    rows : iterable of str
        One line each, indented by two spaces; when there are more than fit, the last line
        says how many were left out (``"… 3 more surfaces"``).
    more : str
        What the left-out rows are (``"surfaces"``, ``"pairs"``).

    Returns
    -------
    str
    """
    rows = list(rows)
    room = MAX_LINES - 1
    if len(rows) > room:
        rows = rows[: room - 1] + [f"… {len(rows) - (room - 1)} {more}"]
    return "\n".join([clip(head)] + [clip("  " + r) for r in rows])


def surface_line(name: str, metrics: dict, blind_spot=None, size: str = "",
                 name_width: int = 0) -> str:
    """One surface in one line: name, size and the headline metrics.

    Parameters
    ----------
    name : str
        Surface (table or stack) name.
    metrics : dict of str -> float
        The surface's metric values: :data:`HEADLINE_METRICS` that are present, else the first
        three.
    blind_spot : BlindSpotReport or None
        Adds ``visible_fraction`` (``n/a`` when the report has none).
    size : str
        E.g. ``"160x120"``.
    name_width : int
        Pad the name to this width (aligned columns).

    Returns
    -------
    str
    """
    keys = [k for k in HEADLINE_METRICS if k in metrics] or list(metrics)[:3]
    parts = [f"{k} {num(metrics[k])}" for k in keys]
    if blind_spot is not None:
        parts.append(f"visible_fraction {num(getattr(blind_spot, 'visible_fraction', None))}")
    head = name.ljust(name_width) + (f"  {size}" if size else "")
    return head + "  " + "  ".join(parts) if parts else head


class ShortRepr:
    """Mixin: IPython's pretty printer (``IPython.lib.pretty.pretty``, the ``text/plain``
    display) shows ``repr(self)``, the short form, and not a field-by-field dump."""

    __slots__ = ()

    def _repr_pretty_(self, p, cycle: bool) -> None:
        """IPython's hook: the short form, ``<ClassName …>`` inside a cycle."""
        if cycle:
            p.text(f"<{type(self).__name__} …>")
            return
        for k, line in enumerate(repr(self).split("\n")):
            if k:
                p.break_()
            p.text(line)
