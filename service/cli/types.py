"""Argument types of the ``brdfdiff`` command, defined once for every command.

Each is an ``argparse`` ``type=`` callable: it returns the parsed value or raises
``argparse.ArgumentTypeError`` with a message naming what is wrong, which argparse reports as
``brdfdiff CMD: error: argument --OPT: MESSAGE`` (exit 2).
"""

from __future__ import annotations

import argparse
import math

from brdfdiff.validation import parse_resolution as _resolution

__all__ = ["positive_int", "nonneg_float", "fraction", "percent", "resolution", "comma_list"]


def positive_int(text: str) -> int:
    """An integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def nonneg_float(text: str) -> float:
    """A finite number >= 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def fraction(text: str) -> float:
    """A number in [0, 1]."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not (0.0 <= v <= 1.0):
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {v}")
    return v


def percent(text: str) -> float:
    """A percentage in [0, 100]."""
    v = nonneg_float(text)
    if v > 100:
        raise argparse.ArgumentTypeError(f"expected a percentage in [0, 100], got {text!r}")
    return v


def resolution(text: str) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480) (:func:`brdfdiff.validation.parse_resolution`)."""
    try:
        return _resolution(text, "resolution")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("resolution: ")) from None


def comma_list(text: str | None) -> tuple[str, ...]:
    """``"a, b,,c"`` -> ("a", "b", "c") (not an argparse type: applied to option values)."""
    return tuple(v.strip() for v in (text or "").split(",") if v.strip())
