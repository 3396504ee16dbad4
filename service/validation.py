"""Checks of user-supplied values shared by the Python API, the CLI, the gate and HTTP.

Each raises ``ValueError`` (or ``TypeError``) whose message starts with the name of the field
at fault, e.g. ``"resolution: 0x10 outside 1..4096"``.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from brdfdiff.errors import InvalidInput

__all__ = ["MAX_SIDE", "parse_resolution", "names"]

#: Largest image side accepted for on-demand tables (pixels).
MAX_SIDE = 4096


def parse_resolution(value, field: str = "resolution") -> tuple[int, int]:
    """A table size: ``"WxH"`` text or a pair of integers, each side in 1..:data:`MAX_SIDE`.

    Returns
    -------
    (int, int)
        (width, height) in pixels.
    """
    if isinstance(value, str):
        try:
            w, h = (int(v) for v in value.lower().split("x"))
        except ValueError:
            raise InvalidInput(f"{field}: expected 'WxH' (e.g. 640x480), got {value!r}") from None
    else:
        try:
            w, h = value
        except (TypeError, ValueError):
            raise InvalidInput(f"{field}: expected (W, H), got {value!r}") from None
        if not all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in (w, h)):
            raise InvalidInput(f"{field}: expected two integers, got {value!r}")
    if not (0 < w <= MAX_SIDE and 0 < h <= MAX_SIDE):
        raise InvalidInput(f"{field}: {w}x{h} outside 1..{MAX_SIDE}")
    return int(w), int(h)


def names(value, field: str) -> list[str] | None:
    """A list of names from a name, a list of names or None (None stays None)."""
    if value is None:
        return None
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, Iterable):
        raise TypeError(f"{field}: expected a list of names, got {type(value).__name__}")
    out = list(value)
    bad = [v for v in out if not isinstance(v, str)]
    if bad:
        raise TypeError(f"{field}: expected names (str), got {bad[0]!r}")
    if not out:
        raise InvalidInput(f"{field}: empty list")
    return out
