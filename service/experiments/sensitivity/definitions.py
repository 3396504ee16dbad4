"""The experiment's definitions: test materials, filters and levels, tasks, metrics and the
response of a metric (module :mod:`brdfdiff.experiments.sensitivity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brdfdiff.brdf import parse_material
from brdfdiff.brdf.measured.common import tabulate
from brdfdiff.brdf.measured.utia import UTIABRDF, utia_axes
from brdfdiff.errors import InvalidInput
from brdfdiff.metrics import METRICS
from brdfdiff.validation import check_names

#: Test materials: name -> (kind, analytic spec). Lobe sums in the spirit of the six UTIA
#: materials of HFM16 Fig. 6; colours are linear RGB albedos, roughness in GGX/Ward units.
MATERIALS: dict[str, tuple[str, dict]] = {
    # carpaint01: dark red base, a sharp high-dynamic-range clear-coat peak plus a broader
    # metallic-flake lobe (the paper notes its high dynamic range and strong speculars).
    "carpaint": ("isotropic", {"name": "carpaint", "lobes": [
        {"model": "lambert", "params": {"albedo": [0.12, 0.015, 0.02]}},
        {"model": "ggx", "params": {"alpha_x": 0.06, "alpha_y": 0.06, "f0": 0.05}},
        {"model": "ggx", "params": {"alpha_x": 0.25, "alpha_y": 0.25,
                                    "f0": [0.5, 0.12, 0.1]}},
    ]}),
    # leather03: brown, mostly diffuse, a weak wide sheen.
    "leather": ("isotropic", {"name": "leather", "lobes": [
        {"model": "lambert", "params": {"albedo": [0.30, 0.17, 0.09]}},
        {"model": "beckmann", "params": {"alpha_x": 0.4, "alpha_y": 0.4, "f0": 0.04}},
    ]}),
    # plastic05: saturated green diffuse base with a white medium-gloss dielectric highlight.
    "plastic": ("isotropic", {"name": "plastic", "lobes": [
        {"model": "lambert", "params": {"albedo": [0.05, 0.30, 0.08]}},
        {"model": "ggx", "params": {"alpha_x": 0.15, "alpha_y": 0.15, "f0": 0.05}},
    ]}),
    # fabric002: bright red satin; strongly anisotropic sheen along the threads.
    "fabric_satin": ("anisotropic", {"name": "fabric_satin", "lobes": [
        {"model": "lambert", "params": {"albedo": [0.35, 0.04, 0.05]}},
        {"model": "ward", "params": {"rho_d": 0.0, "rho_s": [0.25, 0.10, 0.10],
                                     "alpha_x": 0.07, "alpha_y": 0.40}},
    ]}),
    # fabric005: dark blue-grey fabric, weak anisotropic sheen (the paper: dark, low contrast).
    "fabric_dark": ("anisotropic", {"name": "fabric_dark", "lobes": [
        {"model": "lambert", "params": {"albedo": [0.035, 0.04, 0.06]}},
        {"model": "ward", "params": {"rho_d": 0.0, "rho_s": 0.06,
                                     "alpha_x": 0.12, "alpha_y": 0.5}},
    ]}),
    # wood42: varnished wood; brown diffuse, anisotropic highlight along the grain and a
    # slightly glossy isotropic varnish.
    "wood": ("anisotropic", {"name": "wood", "lobes": [
        {"model": "lambert", "params": {"albedo": [0.32, 0.17, 0.08]}},
        {"model": "ggx", "params": {"alpha_x": 0.08, "alpha_y": 0.35,
                                    "f0": [0.30, 0.20, 0.12]}},
        {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2, "f0": 0.03}},
    ]}),
}

#: Paper levels (HFM16 Fig. 5), level 0 (the reference) first.
FILTER_LEVELS: dict[str, tuple[float, ...]] = {
    "smoothing": (0.0, 4.0, 8.0, 12.0, 16.0, 20.0),  # box width in azimuth samples
    "flattening": (0.0, 0.2, 0.4, 0.6, 0.8, 1.0),  # blend weight toward the isotropic BRDF
    "resampling": (0.0, 15.0, 30.0, 45.0, 60.0, 75.0),  # azimuth step in degrees
}
#: Filters applied only to anisotropic materials (flattening of an isotropic BRDF is a no-op).
ANISOTROPIC_ONLY = ("flattening",)

OPTIMIZED_SURFACES = ("surface1", "surface2", "surface3")
BASELINE_SURFACE = "sphere"
#: Row key of the blind-spot share of each pair (not a metric: no sensitivity ratio is taken).
VISIBLE_FRACTION = "visible_fraction"
#: Row key: 1 when the pair's blind-spot report counted the isotropic domain, 0 for 4D
#: (``blind_spot.domain``; both BRDFs of the pair isotropic under ``auto``).
ISOTROPIC_DOMAIN = "blind_spot_isotropic_domain"

CSV_FIELDS = ("material", "kind", "filter", "level", "surface", "metric", "value")


@dataclass(frozen=True)
class Task:
    """One unit of work: a material degraded by one filter at one level."""

    material: str
    filter: str
    level: float


# ------------------------------------------------------------------------------- definitions
#: Smallest image side MS-SSIM accepts (11-pixel window at the 5th scale, 11 * 2**4).
MS_SSIM_MIN_SIDE = 176


def available_metrics(names=None, size=None) -> tuple[list[str], dict[str, str]]:
    """Metrics of the registry that can run here.

    Parameters
    ----------
    names : list of str, optional
        Requested metrics (default: the whole registry).
    size : (W, H), optional
        Image size; MS-SSIM is skipped below :data:`MS_SSIM_MIN_SIDE` pixels.

    Returns
    -------
    metrics : list of str
        In registry order (or the requested order).
    skipped : dict
        ``{name: reason}`` for unavailable metrics (an optional package missing,
        :meth:`brdfdiff.metrics.Metric.unavailable_reason`, e.g. ``vdp``; ``ms_ssim`` on
        images smaller than 176x176).

    Raises
    ------
    ValueError
        Unknown metric name.
    """
    names = list(METRICS) if names is None else list(check_names("metrics", names,
                                                                 list(METRICS), "metric"))
    skipped = {}
    for n in names:
        reason = METRICS[n].unavailable_reason()
        if reason is not None:
            skipped[n] = reason
    if "ms_ssim" in names and size is not None and min(size) < MS_SSIM_MIN_SIDE:
        skipped["ms_ssim"] = (f"needs images of at least {MS_SSIM_MIN_SIDE}x{MS_SSIM_MIN_SIDE} "
                              f"pixels, got {size[0]}x{size[1]}")
    return [n for n in names if n not in skipped], skipped


def identity_value(metric: str) -> float:
    """Value of ``metric`` for two identical images (0, 1 for SSIM-like, inf for PSNR)."""
    spec = METRICS[metric]
    lo, hi = spec.value_range
    return float(lo if spec.direction == "lower" else hi)


def response(metric: str, value: float) -> float:
    """Departure of a metric value from the identity value (>= 0; see the module docstring).

    For PSNR (identity +inf) the response is the display MSE ``10 ** (-PSNR / 10)``.
    """
    value = float(value)
    if metric == "psnr":
        return 0.0 if math.isinf(value) and value > 0 else 10.0 ** (-value / 10.0)
    return abs(value - identity_value(metric))


def tabulate_material(name: str) -> np.ndarray:
    """The material ``name`` of :data:`MATERIALS` sampled at the UTIA directions.

    Same sampling as :func:`brdfdiff.brdf.write_utia` (``f_r`` at theta 0..75 deg step 15,
    phi 0..352.5 deg step 7.5, for incident and view), without the file round trip.

    Returns
    -------
    numpy.ndarray, shape (3, 6, 48, 6, 48), float64
    """
    brdf = parse_material(MATERIALS[name][1])
    theta, phi = utia_axes()
    grid = tabulate(brdf, theta, phi, theta, phi)  # (6, 48, 6, 48, 3) float32
    return np.moveaxis(grid, -1, 0).astype(np.float64)


def _utia_brdf(values: np.ndarray, label: str):
    values = np.ascontiguousarray(values, dtype=np.float64)
    return UTIABRDF(values, label, values.astype("<f8").tobytes())


def make_tasks(materials=None, filters=None, n_levels: int | None = None) -> list[Task]:
    """All (material, filter, level) tasks, level 0 included, in the canonical order.

    Parameters
    ----------
    materials : list of str, optional
        Names from :data:`MATERIALS` (default all, in that order).
    filters : list of str, optional
        Names from :data:`FILTER_LEVELS` (default all).
    n_levels : int, optional
        Use only the first ``n_levels`` non-zero levels of each filter (default all five).

    Raises
    ------
    ValueError
        Unknown material or filter, or ``n_levels`` outside 1..5.
    """
    materials = list(MATERIALS) if materials is None else list(materials)
    filters = list(FILTER_LEVELS) if filters is None else list(filters)
    for kind, names, valid in (("material", materials, MATERIALS),
                               ("filter", filters, FILTER_LEVELS)):
        bad = [n for n in names if n not in valid]
        if bad:
            raise InvalidInput(f"unknown {kind}(s) {', '.join(bad)}; valid: {', '.join(valid)}")
    n_max = len(FILTER_LEVELS["smoothing"]) - 1
    if n_levels is None:
        n_levels = n_max
    if not 1 <= n_levels <= n_max:
        raise InvalidInput(f"--levels must be in 1..{n_max}, got {n_levels}")
    tasks = []
    for m in materials:
        kind = MATERIALS[m][0]
        for f in filters:
            if f in ANISOTROPIC_ONLY and kind != "anisotropic":
                continue
            for level in FILTER_LEVELS[f][: n_levels + 1]:
                tasks.append(Task(m, f, float(level)))
    return tasks
