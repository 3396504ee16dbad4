"""The metric object: what the registry publishes, and its implementations.

A :class:`Metric` holds everything about one metric:

* what the registry publishes (:attr:`~Metric.name`, :attr:`~Metric.direction`,
  :attr:`~Metric.value_range`, :attr:`~Metric.input`, :attr:`~Metric.reference`,
  :attr:`~Metric.stats`),
* its implementations: :attr:`~Metric.fast` (the default, ours) and, where a well-kept library
  computes the same quantity, :attr:`~Metric.reference_implementation`, with the largest
  difference between the two that the test suite accepts (:attr:`~Metric.reference_tolerance`),
* its optional per-pixel map (an implementation's :attr:`Implementation.map`; published as a
  difference map when :attr:`~Metric.map_style` is set),
* what it adds to the reproducibility record (:meth:`Metric.record`, which calls the
  implementation's :attr:`Implementation.record`),
* whether it can run here (:meth:`Metric.unavailable_reason`: an optional package missing).

``implementation="reference"`` for a metric without a reference implementation (or whose
reference library is not installed) runs the fast one; the record's ``implementation`` says
which ran and ``fallback`` why.
"""

from __future__ import annotations

import functools
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from brdfdiff.display import percentile_exact
from brdfdiff.errors import InvalidInput

if TYPE_CHECKING:
    from .context import MetricContext

#: Which implementation computes the metrics: brdfdiff's own (fast) or the reference one.
IMPLEMENTATION_CHOICES = ("fast", "reference")

__all__ = [
    "IMPLEMENTATIONS",
    "Implementation",
    "MapStyle",
    "Metric",
    "DifferenceMap",
    "check_implementation",
    "pixel_stats",
    "numpy_stats",
]

#: Implementation names accepted by :func:`brdfdiff.metrics.compute_metrics`.
IMPLEMENTATIONS = ("fast", "reference")
#: Version of brdfdiff's own metric implementations (bumped when a value changes).
BRDFDIFF_METRICS_VERSION = "brdfdiff-metrics 1"
_DISPLAY_MODEL = "sRGB IEC 61966-2-1, clip [0,1]"


def check_implementation(implementation: str) -> str:
    """``implementation`` if it is one of :data:`IMPLEMENTATIONS`, else ValueError."""
    if implementation not in IMPLEMENTATIONS:
        raise InvalidInput(f"implementation must be one of {list(IMPLEMENTATIONS)}, "
                         f"got {implementation!r}")
    return implementation


@functools.cache
def library_version(distribution: str) -> str:
    """Installed version of a distribution ("brdfdiff": the metric implementation version)."""
    if distribution == "brdfdiff":
        return BRDFDIFF_METRICS_VERSION
    try:
        from importlib.metadata import version

        return version(distribution)
    except Exception:
        return "unknown"


@dataclass(frozen=True)
class Implementation:
    """One way of computing a metric.

    Either ``values(ctx)`` gives the values directly, or ``map(ctx)`` gives a per-pixel map and
    ``reduce(ctx, map)`` the values from it (the map is computed once per context and shared
    with :meth:`Metric.map`).

    Attributes
    ----------
    library : str
        Distribution that computes it ("brdfdiff" for ours, "scikit-image", ...); its version
        goes into the record.
    method : str
        What computes it, for the record (e.g. "numba", "skimage.metrics.structural_similarity").
    values : callable, optional
        ``values(ctx) -> {key: float}``.
    map : callable, optional
        ``map(ctx) -> ndarray (H, W)``.
    reduce : callable, optional
        ``reduce(ctx, map) -> {key: float}``; required with ``map`` when ``values`` is None.
    record : callable, optional
        ``record(ctx) -> dict``: entries added to the metric's reproducibility record.
    needs : frozenset of str
        Shared intermediates worth computing in one fused pass first (``"lab"``: the display,
        luma and CIELAB images, :meth:`MetricContext.prime_lab`).
    requires : str, optional
        Import name of an optional package this implementation needs.
    """

    library: str
    method: str
    values: Callable | None = None
    map: Callable | None = None
    reduce: Callable | None = None
    record: Callable | None = None
    needs: frozenset = frozenset()
    requires: str | None = None

    def __post_init__(self) -> None:
        if self.values is None and (self.map is None or self.reduce is None):
            raise InvalidInput("an Implementation needs values, or map and reduce")

    def version(self) -> str:
        return library_version(self.library)

    def unavailable_reason(self) -> str | None:
        """None if it can run here, else why not (an optional package is missing)."""
        if self.requires is None or importlib.util.find_spec(self.requires) is not None:
            return None
        return f"needs the optional package {self.requires!r} ({self.library}), not installed"


@dataclass(frozen=True)
class MapStyle:
    """How a published per-pixel map is shown: colour range (None = data min/max), colormap."""

    display_range: tuple[float, float] | None = None
    cmap: str = "inferno"
    description: str = ""


@dataclass(frozen=True, eq=False)
class Metric:
    """One registered metric (see the module docstring).

    Attributes
    ----------
    name : str
        Registry key; also the key of the main value.
    direction : str
        "lower" or "higher" is more similar.
    value_range : tuple of float
        Possible values (may include inf).
    input : str
        "linear" or "display" (display-domain metrics record data range, display model and
        exposure), or "brdf": computed from the two BRDFs, not the images
        (:mod:`brdfdiff.metrics.domain`).
    reference : str
        Paper / standard defining the formula.
    fast : Implementation
        The default implementation.
    reference_implementation : Implementation, optional
        A well-kept library's implementation of the same quantity.
    reference_tolerance : float, optional
        Largest absolute difference between the fast and the reference values (every key of
        :meth:`keys`) that the test suite accepts on its images.
    stats : tuple of str
        Extra value keys, e.g. ``("p95", "max")`` -> ``name_p95``, ``name_max``.
    map_style : MapStyle, optional
        Set when the metric publishes its per-pixel map as a difference map.
    """

    name: str
    direction: str
    value_range: tuple
    input: str
    reference: str
    fast: Implementation
    reference_implementation: Implementation | None = None
    reference_tolerance: float | None = None
    stats: tuple = ()
    map_style: MapStyle | None = None
    _keys: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.direction not in ("lower", "higher"):
            raise InvalidInput(f"{self.name}: direction must be 'lower' or 'higher'")
        if self.input not in ("linear", "display", "brdf"):
            raise InvalidInput(f"{self.name}: input must be 'linear', 'display' or 'brdf'")
        if self.map_style is not None and self.fast.map is None:
            raise InvalidInput(f"{self.name}: a published map needs an implementation with a map")
        object.__setattr__(self, "_keys", (self.name, *(f"{self.name}_{s}" for s in self.stats)))

    def keys(self) -> tuple[str, ...]:
        """The value keys it reports (the name, then ``name_<stat>``)."""
        return self._keys

    def unavailable_reason(self) -> str | None:
        """None if the metric can run here, else why not (e.g. an optional package missing)."""
        reason = self.fast.unavailable_reason()
        return None if reason is None else f"metric {self.name!r} {reason}"

    def available(self) -> bool:
        return self.unavailable_reason() is None

    def resolve(self, implementation: str = "fast") -> tuple[str, Implementation, str | None]:
        """(name of what runs, its Implementation, why it is not the one asked for or None).

        "reference" falls back to "fast" when the metric has no reference implementation or
        its library is not installed.
        """
        check_implementation(implementation)
        if implementation == "fast":
            return "fast", self.fast, None
        ref = self.reference_implementation
        if ref is None:
            return "fast", self.fast, f"{self.name} has no reference implementation"
        reason = ref.unavailable_reason()
        if reason is not None:
            return "fast", self.fast, f"reference implementation {reason}"
        return "reference", ref, None

    def _map(self, ctx: MetricContext, which: str, imp: Implementation):
        return ctx.memo((self.name, which, "map"), lambda: imp.map(ctx))

    def values(self, ctx: MetricContext, implementation: str = "fast") -> dict[str, float]:
        """The metric's values (keys :meth:`keys`) for one context."""
        which, imp, _ = self.resolve(implementation)
        if imp.values is not None:
            return imp.values(ctx)
        return imp.reduce(ctx, self._map(ctx, which, imp))

    def map(self, ctx: MetricContext, implementation: str = "fast") -> np.ndarray:
        """Per-pixel map, float32 (H, W) (shared with :meth:`values` within a context)."""
        which, imp, _ = self.resolve(implementation)
        if imp.map is None:
            raise InvalidInput(f"metric {self.name!r} has no per-pixel map")
        return np.asarray(self._map(ctx, which, imp), np.float32)

    def record(self, ctx: MetricContext, implementation: str = "fast") -> dict:
        """Reproducibility record of the metric on ``ctx`` (without timings)."""
        which, imp, why = self.resolve(implementation)
        rec = {
            "direction": self.direction,
            "range": list(self.value_range),
            "input": self.input,
            "implementation": which,
            "library": imp.library,
            "method": imp.method,
            "version": imp.version(),
            "reference": self.reference,
        }
        if why is not None:
            rec["fallback"] = why
        if self.input == "display":
            rec["data_range"] = 1.0
            rec["display_model"] = _DISPLAY_MODEL
            rec["exposure_scale"] = ctx.display_info["exposure_scale"]
        if imp.record is not None:
            rec.update(imp.record(ctx))
        return rec

    def difference_map(self) -> DifferenceMap:
        """This metric's published map as a :class:`DifferenceMap` (needs :attr:`map_style`)."""
        if self.map_style is None:
            raise InvalidInput(f"metric {self.name!r} publishes no map")
        return DifferenceMap(self.name, self.map, self.map_style)


@dataclass(frozen=True)
class DifferenceMap:
    """A published per-pixel map: ``compute(ctx, implementation) -> float32 (H, W)``."""

    name: str
    compute: Callable
    style: MapStyle = MapStyle()


# --- helpers shared by the metric definitions ---------------------------------------------


def pixel_stats(name: str) -> Callable:
    """``reduce(ctx, map)``: mean, exact 95th percentile and max over the region (fast path).

    The percentile equals ``np.percentile(v.astype(float64), 95)`` bit for bit
    (:func:`brdfdiff.display.percentile_exact`, O(n) selection).
    """

    def reduce(ctx, m):
        v = np.ascontiguousarray(ctx.select(m), dtype=np.float32)
        return {name: float(v.mean(dtype=np.float64)),
                f"{name}_p95": float(percentile_exact(v, 95, np.float64)),
                f"{name}_max": float(v.max())}

    return reduce


def numpy_stats(name: str) -> Callable:
    """``reduce(ctx, map)`` of :func:`pixel_stats` in plain numpy on the map's own dtype."""

    def reduce(ctx, m):
        v = np.asarray(ctx.select(m), dtype=np.float64)
        return {name: float(v.mean()), f"{name}_p95": float(np.percentile(v, 95)),
                f"{name}_max": float(v.max())}

    return reduce


def region_mean(name: str) -> Callable:
    """``reduce(ctx, map)``: float64 mean of the map over the region."""

    def reduce(ctx, m):
        return {name: float(ctx.select(m).mean(dtype=np.float64))}

    return reduce
