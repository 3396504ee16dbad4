"""The result types of a comparison: :class:`SurfaceResult` per surface and
:class:`CompareResult` for the pair, with the JSON shape every front end shares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .json_safe import json_float, json_safe

__all__ = ["SurfaceResult", "CompareResult"]


@dataclass
class SurfaceResult:
    """Everything computed for one surface (for a view stack: metrics are the mean over the
    views, ``views`` holds each view's values, and images and maps are the views stacked
    vertically).

    ``reference_linear`` and ``reference_display`` of a single-view surface may be the
    read-only arrays of the reference cache, shared with other results: copy them before
    modifying them.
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

    def to_json(self) -> dict:
        out = {
            "metrics": {k: json_float(v) for k, v in self.metrics.items()},
            "table": self.table,
            "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
        }
        if self.views:
            out["views"] = [{k: json_float(v) for k, v in m.items()} for m in self.views]
        if self.blind_spot is not None:
            out["blind_spot"] = self.blind_spot.to_json()
        return out

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.notebook.surface_html`)."""
        from .notebook import surface_html

        return surface_html(self)


@dataclass
class CompareResult:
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

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.notebook.compare_html`)."""
        from .notebook import compare_html

        return compare_html(self)
