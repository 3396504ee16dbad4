"""Image-difference metrics for comparing two renders (Havran et al. 2016, sec. 8).

Registry
--------
:data:`METRICS` maps a metric name to a :class:`Metric` object (:mod:`brdfdiff.metrics.base`),
which holds what the registry publishes (direction, range, input domain, reference), its
implementations, its optional per-pixel map and what it adds to the reproducibility record.
The objects are defined one family per module (:mod:`~brdfdiff.metrics.pixelwise`,
:mod:`~brdfdiff.metrics.colordiff`, :mod:`~brdfdiff.metrics.structural`,
:mod:`~brdfdiff.metrics.perceptual`); the numeric kernels live in :mod:`~.color`,
:mod:`~.ssim`, :mod:`~.flip`, :mod:`~._filters`, :mod:`~._reduce`.  Adding a metric is one
module defining a ``Metric`` and one line in :data:`METRICS`.

Implementations
---------------
``implementation="fast"`` (default): ours.  ``"reference"``: a well-kept library's
implementation where one exists (scikit-image for SSIM, CIELAB ΔE; colour-science for ΔE_ITP;
flip-evaluator for FLIP when installed; numpy for RMSE/PSNR); for a metric without one the
fast implementation runs, and its record says ``"implementation": "fast"`` with a
``"fallback"`` reason.

Region
------
``region="image"`` evaluates over the whole image, as the paper does;
``region="lit"`` restricts the statistics to the pixels of ``mask`` (the
lit / foreground pixels).  Windowed metrics (SSIM, MS-SSIM, C-SSIM) still
use all pixels inside each window but average only over masked window
centres.

Inputs
------
``ref_linear``, ``test_linear``: float (H, W, 3) linear RGB (Rec.709), given to a
:class:`MetricContext`.  Display-domain metrics use :func:`brdfdiff.display.to_display` output
(sRGB-encoded, [0, 1], one exposure derived from the reference).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence

import numpy as np

from brdfdiff.validation import check_names

from .base import (
    IMPLEMENTATIONS,
    DifferenceMap,
    Implementation,
    MapStyle,
    Metric,
    check_implementation,
)
from .colordiff import DELTA_E76, DELTA_E2000, DELTA_E_ITP
from .context import MetricContext, PreparedReference
from .domain import DOMAIN_ERROR
from .perceptual import FLIP, FLIP_HDR, VDP
from .pixelwise import ABS_DIFF, PSNR, RMSE, RMSE_DISPLAY
from .structural import C_SSIM, MS_SSIM, SSIM

__all__ = [
    "METRICS",
    "DEFAULT_METRICS",
    "MAPS",
    "IMPLEMENTATIONS",
    "Metric",
    "Implementation",
    "MapStyle",
    "DifferenceMap",
    "MetricContext",
    "PreparedReference",
    "compute_metrics",
    "compute_metrics_trusted",
    "difference_maps",
    "difference_maps_trusted",
]

#: The registry, in publication order.
METRICS: dict[str, Metric] = {m.name: m for m in [
    RMSE,
    RMSE_DISPLAY,
    PSNR,
    DELTA_E76,
    DELTA_E2000,
    DELTA_E_ITP,
    SSIM,
    MS_SSIM,
    C_SSIM,
    FLIP,
    FLIP_HDR,
    VDP,
    DOMAIN_ERROR,
]}

DEFAULT_METRICS = ["rmse", "psnr", "delta_e2000", "ssim", "c_ssim"]

#: Published per-pixel maps: the metrics' maps (in registry order), then ``abs_diff``.
MAPS: dict[str, DifferenceMap] = {
    **{m.name: m.difference_map() for m in METRICS.values() if m.map_style is not None},
    ABS_DIFF.name: ABS_DIFF,
}


def compute_metrics(ctx: MetricContext, metrics: Sequence[str] = DEFAULT_METRICS,
                    implementation: str = "fast") -> dict:
    """Compute several metrics of one comparison.

    Parameters
    ----------
    ctx : MetricContext
        The comparison (images, mask, region, display settings); built with
        ``MetricContext(ref, test, mask, region, display)`` or
        :meth:`MetricContext.from_prepared`.  Maps and intermediates computed here are kept
        in it (:func:`difference_maps` reuses them).
    metrics : sequence of str
        Names from :data:`METRICS`.
    implementation : {"fast", "reference"}
        Which implementation runs (see the module docstring).

    Returns
    -------
    dict
        ``values``: {name: float, plus e.g. ``delta_e2000_p95``};
        ``metrics``: per metric {direction, range, input, implementation (the one that ran),
        library, method, version, reference, time_ms, fallback (when "reference" ran
        "fast"), data_range / display model / exposure for display-domain metrics, and the
        metric's own entries (e.g. ``exposures``)}; ``display``: display-transform info
        (None if no metric used the display images); ``region``; ``skipped``:
        {name: reason} for metrics that cannot run here (an optional package missing).

    Raises
    ------
    ValueError
        Unknown metric or implementation name.
    TypeError
        ``ctx`` is not a :class:`MetricContext`.
    """
    if not isinstance(ctx, MetricContext):
        raise TypeError(f"ctx: expected a MetricContext, got {type(ctx).__name__} (build one "
                        "with MetricContext(ref, test, mask, region, display))")
    check_implementation(implementation)
    names = check_names("metrics", metrics, list(METRICS), "metric")  # the one check
    return compute_metrics_trusted(ctx, names, implementation)


def compute_metrics_trusted(ctx: MetricContext, metrics: Sequence[str],
                            implementation: str) -> dict:
    """:func:`compute_metrics` of names and an implementation already checked (a
    :class:`brdfdiff.request.CompareRequest`'s fields, as the engine passes them): nothing is
    checked again.  Same parameters and result."""
    specs = [METRICS[n] for n in metrics]
    needs = set()
    for m in specs:
        if m.available():
            needs |= m.resolve(implementation)[1].needs
    t_prime = time.perf_counter()
    if "lab" in needs:
        ctx.prime_lab()
    # the fused display pass is charged to the first display-domain metric
    t_prime = time.perf_counter() - t_prime
    values: dict[str, float] = {}
    info: dict[str, dict] = {}
    skipped: dict[str, str] = {}
    for m in specs:
        reason = m.unavailable_reason()
        if reason is not None:
            skipped[m.name] = reason
            continue
        t0 = time.perf_counter()
        values.update(m.values(ctx, implementation))
        ms = 1e3 * (time.perf_counter() - t0)
        if m.input == "display" and t_prime:
            ms += 1e3 * t_prime
            t_prime = 0.0
        rec = m.record(ctx, implementation)
        info[m.name] = {**rec, "time_ms": ms}
    return {
        "values": values,
        "metrics": info,
        "display": ctx.display_info_if_computed(),
        "region": ctx.region,
        "skipped": skipped,
    }


def difference_maps(ctx: MetricContext, names: Iterable[str] = tuple(MAPS),
                    implementation: str = "fast") -> dict[str, np.ndarray]:
    """Per-pixel maps (float32 (H, W)) of :data:`MAPS`, reusing what the metrics computed.

    Raises
    ------
    ValueError
        Unknown map or implementation name.
    """
    check_implementation(implementation)
    return difference_maps_trusted(ctx, check_names("maps", list(names), list(MAPS), "map"),
                                   implementation)


def difference_maps_trusted(ctx: MetricContext, names: Sequence[str],
                            implementation: str) -> dict[str, np.ndarray]:
    """:func:`difference_maps` of map names and an implementation already checked (a
    :class:`brdfdiff.request.CompareRequest`'s, as the engine passes them): nothing is checked
    again."""
    # the fused display/luma/CIELAB pass the metrics of these maps would have primed (when
    # the metrics ran first it is done already; alone, as for a kept result's images, it
    # saves a separate conversion per map)
    needs = set()
    for n in names:
        m = METRICS.get(n)
        if m is not None and m.available():
            needs |= m.resolve(implementation)[1].needs
    if "lab" in needs:
        ctx.prime_lab()
    return {n: MAPS[n].compute(ctx, implementation) for n in names}
