"""Checks of user-supplied values shared by the Python API, the CLI, the gate and HTTP.

Each raises ``ValueError`` (or ``TypeError``) whose message starts with the name of the field
at fault, e.g. ``"resolution: 0x10 outside 1..4096"``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from brdfdiff.errors import InvalidInput, NotFound

__all__ = ["MAX_SIDE", "MAX_SAMPLES", "parse_resolution", "names", "unique_names", "check_names",
           "check_surfaces", "check_choice", "check_resolution", "check_samples"]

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


#: Largest blind-spot density: ``samples_per_axis`` of :mod:`brdfdiff.blindspot` (sub-intervals
#: per axis and cell), the option ``blind_spot_samples`` of every front end.
MAX_SAMPLES = 16


def unique_names(field: str, names) -> tuple[str, ...]:
    """``names`` (one name, or a list of names) as a tuple of non-empty strings without
    repeats, the first occurrence kept: the one rule for a list of names, which every front
    end applies (:func:`names` first turns None and the wrong types away).

    Raises
    ------
    InvalidInput
        ``"{field}: expected names (str), got 3"``.
    """
    if isinstance(names, str):
        names = (names,)
    out = tuple(dict.fromkeys(names))
    for name in out:
        if not isinstance(name, str) or not name:
            raise InvalidInput(f"{field}: expected names (str), got {name!r}", field)
    return out


def check_names(field: str, names, valid: Sequence[str], what: str) -> tuple[str, ...]:
    """:func:`unique_names` of ``names``, each one of ``valid``.

    Raises
    ------
    InvalidInput
        ``"{field}: unknown {what} 'x'; valid: a, b"`` (the first unknown name), or an error
        of :func:`unique_names`.
    """
    names = unique_names(field, names)
    for name in names:
        if name not in valid:
            raise InvalidInput(f"{field}: unknown {what} {name!r}; valid: {', '.join(valid)}",
                               field)
    return names


def check_surfaces(names, known: Iterable[str]) -> None:
    """Every name of ``names`` is one of ``known``, else ``NotFound`` ``"surfaces: unknown
    surface 'x'; available: a, b"`` (``kind="surface"``)."""
    known = list(known)
    for n in names:
        if n not in known:
            raise NotFound(f"surfaces: unknown surface {n!r}; available: {', '.join(known)}",
                           kind="surface")


def check_choice(field: str, value, valid: Sequence[str]) -> str:
    """``value`` if it is one of ``valid``, else ``InvalidInput`` ``"{field}: expected one of
    a, b, got 'x'"``."""
    if not isinstance(value, str) or value not in valid:
        raise InvalidInput(f"{field}: expected one of {', '.join(valid)}, got {value!r}", field)
    return value


def check_resolution(field: str, value) -> tuple[int, int] | None:
    """A table size ``(W, H)`` from ``(W, H)``, ``[W, H]`` or ``"WxH"`` (each side in
    1..4096: :func:`parse_resolution`, the one check of a size); None stays
    None."""
    return None if value is None else parse_resolution(value, field)


def check_samples(field: str, value) -> int:
    """A blind-spot density (``samples_per_axis``): an integer in 1..16, else ``InvalidInput``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) \
            or not 1 <= int(value) <= MAX_SAMPLES:
        raise InvalidInput(f"{field}: expected an integer in 1..{MAX_SAMPLES}, got {value!r}",
                           field)
    return int(value)
