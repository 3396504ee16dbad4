"""The result types of a comparison: :class:`SurfaceResult` per surface and
:class:`CompareResult` for the pair, with the JSON shape every front end shares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .json_safe import json_float, json_safe
from .notebook.html import brdf_label
from .notebook.results import compare_html, surface_html
from .reprs import ShortRepr, block, clip, num, surface_line

__all__ = ["SurfaceResult", "CompareResult"]


def _size(table: dict, short: bool = False) -> str:
    """``"160x120"``, or for a stack ``"160x120, 2 views"`` (``short``: ``"160x120 x2"``), from
    a result's table record."""
    if not isinstance(table, dict) or "width" not in table:
        return ""
    size = f"{table['width']}x{table['height']}"
    if not table.get("views"):
        return size
    return size + (f" x{table['views']}" if short else f", {table['views']} views")


@dataclass(repr=False)
class SurfaceResult(ShortRepr):
    """Everything computed for one surface (for a view stack: metrics are the mean over the
    views, ``views`` holds each view's values, and images and maps are the views stacked
    vertically).

    ``reference_linear`` and ``reference_display`` of a single-view surface may be the
    read-only arrays of the reference cache, shared with other results: copy them before
    modifying them.

    ``missing_pixels`` counts the pixels left out because the reference or the test BRDF has
    no measurement there (a missing bin of a MERL file; all views of a stack together), and
    ``missing_mask`` (bool, the images' shape, or None when there are none) says which they
    are: they are in no metric, statistic or pixel rule, both renders are 0 there, and the
    maps hold what those 0 pixels give (:data:`brdfdiff.engine.MISSING_DATA_RULE`).
    """

    name: str
    metrics: dict[str, float]
    metric_info: dict
    maps: dict[str, np.ndarray]
    reference_linear: np.ndarray
    test_linear: np.ndarray
    reference_display: np.ndarray
    test_display: np.ndarray
    timings_ms: dict[str, float]
    table: dict
    views: list[dict] = field(default_factory=list)
    blind_spot: object = None  # brdfdiff.blindspot.BlindSpotReport, or None when off
    missing_pixels: int = 0
    missing_mask: np.ndarray | None = None

    def to_json(self) -> dict:
        out = {
            "metrics": {k: json_float(v) for k, v in self.metrics.items()},
            "table": self.table,
            "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
            "missing_pixels": int(self.missing_pixels),
        }
        if self.views:
            out["views"] = [{k: json_float(v) for k, v in m.items()} for m in self.views]
        if self.blind_spot is not None:
            out["blind_spot"] = self.blind_spot.to_json()
        return out

    def __repr__(self) -> str:
        """The short form (at most 10 lines): surface, size, metrics, maps, blind spot.

        The full record is :meth:`to_json` and the HTML display.
        """
        t = self.table if isinstance(self.table, dict) else {}
        lit = f", {t['lit_pixels']:,} lit pixels" if "lit_pixels" in t else ""
        rows = []
        line = ""
        for k, v in self.metrics.items():
            part = f"{k} {num(v)}"
            if line and len(line) + 2 + len(part) > 90:
                rows.append(line)
                line = ""
            line = f"{line}  {part}" if line else part
        if line:
            rows.append(line)
        rows = rows[:5]
        if self.blind_spot is not None:
            b = self.blind_spot
            if getattr(b, "visible_fraction", None) is None:
                rows.append(clip(f"blind spot: {getattr(b, 'reason', 'not computable')}", 90))
            else:
                rows.append(f"blind spot: visible_fraction {num(b.visible_fraction)} "
                            f"({getattr(b, 'domain', '?')} domain, domain_error "
                            f"{num(getattr(b, 'domain_error', None))})")
        if self.maps:
            rows.append(clip("maps: " + ", ".join(self.maps), 90))
        return block(f"SurfaceResult {self.name}: {_size(t) or 'no table record'}{lit}", rows)

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.notebook.results.surface_html`)."""
        return surface_html(self)


@dataclass(repr=False)
class CompareResult(ShortRepr):
    """The result of :func:`compare`: per-surface results plus a reproducibility record."""

    reference: dict
    test: dict
    surfaces: dict[str, SurfaceResult]
    reproducibility: dict

    def to_json(self) -> dict:
        """The JSON shape shared by ``brdfdiff compare --json``, ``check`` and the HTTP API.

        Non-finite numbers (e.g. PSNR of identical images, open metric ranges) become the
        strings ``"inf"``, ``"-inf"``, ``"nan"`` so the document is strict JSON.
        """
        return json_safe({
            "reference": self.reference,
            "test": self.test,
            "surfaces": {n: s.to_json() for n, s in self.surfaces.items()},
            "reproducibility": self.reproducibility,
        })

    def __repr__(self) -> str:
        """The short form (at most 10 lines): the pair's labels, then per surface its size and
        headline metrics (``delta_e2000``, ``ssim``, ``flip`` when computed,
        ``visible_fraction`` when a blind-spot report exists).

        The full record is :meth:`to_json` and the HTML display.
        """
        width = max((len(n) for n in self.surfaces), default=0)
        sizes = {n: _size(s.table, short=True) for n, s in self.surfaces.items()}
        size_width = max((len(v) for v in sizes.values()), default=0)
        rows = [f"reference  {brdf_label(self.reference)}", f"test       {brdf_label(self.test)}"]
        rows += [surface_line(n, s.metrics, s.blind_spot, sizes[n].ljust(size_width), width)
                 for n, s in self.surfaces.items()]
        count = len(self.surfaces)
        return block(f"CompareResult: {count} surface{'s' if count != 1 else ''}", rows,
                     "more surfaces (.surfaces, .to_json())")

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.notebook.results.compare_html`)."""
        return compare_html(self)
