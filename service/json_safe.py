"""The one convention for numbers JSON cannot hold: brdfdiff's documents are strict JSON.

A non-finite float becomes the string ``"inf"``, ``"-inf"`` or ``"nan"`` (PSNR of identical
images is ``"inf"``; an open metric range ends in ``"inf"``); numpy scalars become Python
numbers.  Every JSON document brdfdiff writes goes through :func:`json_safe`: the compare
result (``brdfdiff compare --json``, the HTTP API), the gate's report and the sensitivity
experiment's summary.
"""

from __future__ import annotations

import math

__all__ = ["json_safe", "json_float"]


def json_float(value) -> float | str:
    """``value`` as a float, or ``"inf"`` / ``"-inf"`` / ``"nan"`` when it is not finite."""
    v = float(value)
    if math.isfinite(v):
        return v
    return "inf" if v > 0 else ("-inf" if v < 0 else "nan")


def json_safe(obj):
    """``obj`` with every non-finite float replaced (:func:`json_float`), numpy scalars made
    Python numbers, tuples made lists and dictionary keys made strings (recursively)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, float):
        return json_float(obj)
    if hasattr(obj, "item"):  # a numpy scalar
        return json_safe(obj.item())
    return obj
