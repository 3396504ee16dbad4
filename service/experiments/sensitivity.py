"""Sensitivity of image metrics to BRDF degradations, per surface (HFM16 Sections 5.1, 5.2, 8).

The experiment of the paper's Fig. 15, on materials we can ship: six analytic lobe sums (three
isotropic, three anisotropic, :data:`MATERIALS`) are tabulated in the UTIA layout
``(3, 6, 48, 6, 48)`` (15 deg theta / 7.5 deg phi steps), degraded by the three Section 5.1
filters at five levels each (:data:`FILTER_LEVELS`; flattening only on anisotropic materials, as
in the paper), and every (reference, degraded) pair is compared on every surface with every
available metric.

* **Reference** = the UTIA-tabulated material (filter level 0), read back through the same
  :class:`~brdfdiff.brdf.measured.utia.UTIABRDF` interpolation as the test, so the tabulation error
  cancels; **test** = the filtered table.
* **Response** of a metric = ``|value - identity|`` where ``identity`` is the value for identical
  images (:func:`identity_value`: 0 for "lower is more similar" metrics, 1 for SSIM / MS-SSIM,
  10 for VDP). PSNR is infinite for identical images, so its response is the display MSE
  ``10 ** (-PSNR / 10)`` it is computed from.
* **Sensitivity ratio** of surface ``S`` for metric ``m`` (:func:`sensitivity_ratios`)::

      ratio(S, m) = mean_{material, filter, level > 0} response(S, m)
                    / mean_{material, filter, level > 0} response(sphere, m)

  i.e. how many times larger the metric's average departure from "identical" is on ``S`` than
  on the sphere, for the same set of degradations. The paper reports 2-3x for its optimized
  surfaces and pixel-wise metrics.

The work is split into one task per (material, filter, level), run in worker processes
(:func:`run_experiment`); every task is deterministic and rows are emitted in a fixed order, so
the result does not depend on the number of workers.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brdfdiff.precompute.atomic import atomic_path
from brdfdiff.errors import InvalidInput
from brdfdiff.json_safe import json_safe

__all__ = [
    "MATERIALS",
    "FILTER_LEVELS",
    "OPTIMIZED_SURFACES",
    "BASELINE_SURFACE",
    "Task",
    "available_metrics",
    "identity_value",
    "response",
    "tabulate_material",
    "make_tasks",
    "run_task",
    "run_experiment",
    "sensitivity_ratios",
    "write_csv",
    "read_csv",
    "write_plot",
    "write_summary",
]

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
    from brdfdiff.metrics import METRICS

    from brdfdiff.request import check_names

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
    from brdfdiff.metrics import METRICS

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
    from brdfdiff.brdf import parse_material
    from brdfdiff.brdf.measured.common import tabulate
    from brdfdiff.brdf.measured.utia import utia_axes

    brdf = parse_material(MATERIALS[name][1])
    theta, phi = utia_axes()
    grid = tabulate(brdf, theta, phi, theta, phi)  # (6, 48, 6, 48, 3) float32
    return np.moveaxis(grid, -1, 0).astype(np.float64)


def _utia_brdf(values: np.ndarray, label: str):
    from brdfdiff.brdf.measured.utia import UTIABRDF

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


# ------------------------------------------------------------------------------------ workers
_WORKER: dict = {}
_TABLE_CACHE: dict[str, np.ndarray] = {}


def _init_worker(tables_dir: str, single_thread: bool) -> None:
    """Process-pool initializer: a read-only table store; one numba thread per worker."""
    if single_thread:
        try:
            import numba

            numba.set_num_threads(1)
        except Exception:  # pragma: no cover - numba without a threading layer
            pass
    from brdfdiff.engine import TableStore

    _WORKER["store"] = TableStore(tables_dir, build_missing=False)


def run_task(task: Task, surfaces, metrics, resolution, store=None,
             region: str = "image") -> list[tuple]:
    """Compare the reference and the degraded version of one task on every surface.

    Parameters
    ----------
    task : Task
    surfaces, metrics : list of str
    resolution : (W, H) or None
    store : brdfdiff.engine.TableStore, optional
        Default: the worker's store (set by the pool initializer).
    region : {"image", "lit"}
        Metrics over the whole image (as the paper) or over the lit pixels only.

    Returns
    -------
    list of tuple
        ``(material, kind, filter, level, surface, metric_key, value)`` rows; ``metric_key``
        includes the extra statistics (e.g. ``delta_e2000_p95``).
    """
    from brdfdiff.brdf import apply_filter
    from brdfdiff.engine import compare

    store = store or _WORKER["store"]
    ref_values = _TABLE_CACHE.get(task.material)
    if ref_values is None:
        ref_values = _TABLE_CACHE[task.material] = tabulate_material(task.material)
    test_values = apply_filter(ref_values, task.filter, task.level)
    ref = _utia_brdf(ref_values, f"{task.material}.bin")
    test = _utia_brdf(test_values, f"{task.material}_{task.filter}{task.level:g}.bin")
    result = compare(ref, test, surfaces=list(surfaces), metrics=list(metrics),
                     resolution=resolution, region=region, store=store)
    kind = MATERIALS[task.material][0]
    rows = []
    for s in surfaces:
        for key, value in result.surfaces[s].metrics.items():
            rows.append((task.material, kind, task.filter, task.level, s, key, float(value)))
        report = result.surfaces[s].blind_spot
        if report is not None:  # the share of the BRDF difference the surface sees
            vf = report.visible_fraction
            rows.append((task.material, kind, task.filter, task.level, s, VISIBLE_FRACTION,
                         float("nan") if vf is None else float(vf)))
            rows.append((task.material, kind, task.filter, task.level, s, ISOTROPIC_DOMAIN,
                         1.0 if report.domain == "isotropic" else 0.0))
    return rows


def run_experiment(surfaces=None, metrics=None, materials=None, filters=None,
                   n_levels=None, resolution=None, workers: int = 1, store=None,
                   region: str = "image", log=None) -> dict:
    """Run the whole experiment.

    Parameters
    ----------
    surfaces : list of str, optional
        Table names (default: the five shipped surfaces).
    metrics : list of str, optional
        Metric names (default: every available metric of the registry).
    materials, filters, n_levels
        See :func:`make_tasks`.
    resolution : (W, H), optional
        Table size (default: each recipe's, 640x480).
    workers : int
        Worker processes (1 = run in this process).
    store : brdfdiff.engine.TableStore, optional
        Where tables are read or built (default ``TableStore()``); they are built here, before
        the workers start, which then only read them.
    region : {"image", "lit"}
        See :func:`run_task`.
    log : callable, optional
        Progress lines.

    Returns
    -------
    dict
        ``rows`` (list of CSV tuples, canonical order), ``metrics``, ``skipped``, ``surfaces``,
        ``tasks`` (count), ``resolution`` [W, H], ``workers``, ``seconds``.
    """
    from brdfdiff.precompute.recipes import SHIPPED
    from brdfdiff.engine import TableStore

    t_start = time.perf_counter()
    log = log or (lambda line: None)
    store = store or TableStore()
    surfaces = list(surfaces or SHIPPED)
    for s in surfaces:
        store.recipe(s)  # LookupError on unknown names
    tasks = make_tasks(materials, filters, n_levels)
    if workers < 1:
        raise InvalidInput(f"--workers must be >= 1, got {workers}")
    if region not in ("image", "lit"):
        raise InvalidInput(f"region must be 'image' or 'lit', got {region!r}")
    size = tuple(int(v) for v in resolution) if resolution else None
    res = list(size or store.default_size(surfaces[0]))
    metrics, skipped = available_metrics(metrics, res)
    if not metrics:
        raise InvalidInput("no metric left to compute")
    for name, why in skipped.items():
        log(f"skipping metric {name}: {why}")
    for s in surfaces:
        store.get(s, size)  # build missing tables once, here
    log(f"{len(tasks)} tasks x {len(surfaces)} surfaces x {len(metrics)} metrics at "
        f"{res[0]}x{res[1]}, {workers} worker(s)")
    rows: list[tuple] = []
    done = 0

    def _progress(task):
        nonlocal done
        done += 1
        log(f"[{done}/{len(tasks)}] {task.material} {task.filter} {task.level:g} "
            f"({time.perf_counter() - t_start:.0f} s)")

    if workers == 1:
        for task in tasks:
            rows.extend(run_task(task, surfaces, metrics, size, store, region))
            _progress(task)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                 initargs=(str(store.directory), True)) as pool:
            futures = [pool.submit(run_task, t, surfaces, metrics, size, None, region)
                       for t in tasks]
            for task, fut in zip(tasks, futures, strict=True):
                rows.extend(fut.result())
                _progress(task)
    return {"rows": rows, "metrics": metrics, "skipped": skipped, "surfaces": surfaces,
            "materials": list(dict.fromkeys(t.material for t in tasks)),
            "filters": list(dict.fromkeys(t.filter for t in tasks)),
            "tasks": len(tasks), "resolution": res, "workers": workers, "region": region,
            "seconds": time.perf_counter() - t_start}


# ------------------------------------------------------------------------------------ analysis
def _main_rows(rows, metrics):
    keep = set(metrics)
    return [r for r in rows if r[5] in keep]


def sensitivity_ratios(rows, metrics, surfaces, baseline: str = BASELINE_SURFACE) -> dict:
    """Mean response per surface and its ratio to the baseline surface, per metric.

    Parameters
    ----------
    rows : list of tuple
        CSV rows ``(material, kind, filter, level, surface, metric, value)``.
    metrics, surfaces : list of str
    baseline : str
        Denominator surface (the sphere).

    Returns
    -------
    dict
        ``{metric: {"mean_response": {surface: float}, "ratio": {surface: float},
        "ratio_by_filter": {filter: {surface: float}}, "ratio_by_kind": {kind: {surface:
        float}}, "n": int}}``; the means run over every (material, filter, level > 0) of the
        rows; a ratio is NaN where the baseline mean is 0 or the baseline is absent.
    """
    acc = defaultdict(list)  # (metric, group, surface) -> responses
    cases = defaultdict(set)
    for material, kind, filt, level, surface, metric, value in _main_rows(rows, metrics):
        if float(level) == 0.0:
            continue
        r = response(metric, value)
        for group in ("all", f"filter:{filt}", f"kind:{kind}"):
            acc[(metric, group, surface)].append(r)
        cases[metric].add((material, filt, float(level)))

    def ratios(metric, group):
        means = {s: float(np.mean(acc[(metric, group, s)])) for s in surfaces
                 if acc.get((metric, group, s))}
        base = means.get(baseline)
        out = {s: (v / base if base else float("nan")) for s, v in means.items()}
        return means, out

    summary = {}
    for m in metrics:
        means, ratio = ratios(m, "all")
        groups = sorted({g for (mm, g, _) in acc if mm == m and g != "all"})
        summary[m] = {
            "mean_response": means,
            "ratio": ratio,
            "ratio_by_filter": {g.split(":", 1)[1]: ratios(m, g)[1] for g in groups
                                if g.startswith("filter:")},
            "ratio_by_kind": {g.split(":", 1)[1]: ratios(m, g)[1] for g in groups
                              if g.startswith("kind:")},
            "n": len(cases[m]),
        }
    return summary


def visible_fraction_medians(rows, surfaces) -> dict:
    """Median ``visible_fraction`` (the blind-spot report, :mod:`brdfdiff.blindspot`) of the
    degraded pairs (level > 0) per surface, with the number of pairs it is defined for, also
    per material kind and per domain of the pair's report (``"isotropic"`` when both BRDFs
    are isotropic, else ``"4d"``), and how many pairs were counted on the isotropic domain.

    Returns
    -------
    dict
        ``{surface: {"median": float, "n": int, "isotropic_domain": int,
        "by_kind": {kind: {"median", "n"}}, "by_domain": {domain: {"median", "n"}}}}``; NaN
        (n 0) where no pair had a value.
    """
    values = {}
    domain = {}
    for material, kind, filt, level, surface, metric, value in rows:
        if float(level) <= 0:
            continue
        key = (material, kind, filt, float(level), surface)
        if metric == VISIBLE_FRACTION and math.isfinite(float(value)):
            values[key] = float(value)
        elif metric == ISOTROPIC_DOMAIN:
            domain[key] = "isotropic" if float(value) == 1.0 else "4d"
    acc, by_kind, by_domain = defaultdict(list), defaultdict(list), defaultdict(list)
    for key, v in values.items():
        acc[key[4]].append(v)
        by_kind[key[4], key[1]].append(v)
        by_domain[key[4], domain.get(key, "4d")].append(v)

    def med(vs):
        return {"median": float(np.median(vs)) if vs else float("nan"), "n": len(vs)}

    kinds = sorted({k for _, k in by_kind})
    return {s: {**med(acc[s]), "isotropic_domain": len(by_domain[s, "isotropic"]),
                "by_kind": {k: med(by_kind[s, k]) for k in kinds},
                "by_domain": {d: med(by_domain[s, d]) for d in ("isotropic", "4d")}}
            for s in surfaces}


# ------------------------------------------------------------------------------------- outputs
def write_csv(path, rows) -> Path:
    """Write the response rows (header :data:`CSV_FIELDS`); values with 17 significant digits."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_FIELDS)
        for m, k, f, level, s, metric, v in rows:
            w.writerow([m, k, f, f"{level:g}", s, metric, repr(float(v))])
    return path


def read_csv(path) -> list[tuple]:
    """Read rows written by :func:`write_csv` (level and value as floats)."""
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return [(r["material"], r["kind"], r["filter"], float(r["level"]), r["surface"],
                 r["metric"], float(r["value"])) for r in reader]


def _level_curves(rows, metric, filt, surfaces):
    """{surface: (levels, mean value over materials)} for one metric and filter."""
    vals = defaultdict(list)
    for _material, _, f, level, s, mm, v in rows:
        if mm == metric and f == filt:
            vals[(s, float(level))].append(v)
    curves = {}
    for s in surfaces:
        levels = sorted(lv for (ss, lv) in vals if ss == s)
        curves[s] = (np.array(levels), np.array([np.mean(vals[(s, lv)]) for lv in levels]))
    return curves


_UNITS = {"smoothing": "box width (azimuth samples)", "flattening": "blend weight",
          "resampling": "azimuth step (deg)"}


def write_plot(path, rows, metrics, filters, surfaces, title: str = "") -> Path:
    """Grid of metric value vs filter level: rows = metrics, columns = filters, lines =
    surfaces, each point the mean over the materials the filter was applied to.

    Non-finite points (PSNR of identical images) are left out.
    """
    # matplotlib's object API: no pyplot state, no backend switched in the caller's process
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    from brdfdiff.metrics import METRICS

    main = _main_rows(rows, metrics)
    fig = Figure(figsize=(3.6 * len(filters), 2.3 * len(metrics) + 0.6))
    axes = fig.subplots(len(metrics), len(filters), squeeze=False)
    colors = dict(zip(surfaces, colormaps["tab10"].colors, strict=False))
    for i, m in enumerate(metrics):
        for j, f in enumerate(filters):
            ax = axes[i][j]
            for s, (lv, mean) in _level_curves(main, m, f, surfaces).items():
                ok = np.isfinite(mean)
                ax.plot(lv[ok], mean[ok], marker="o", ms=3, lw=1.4 if s != "sphere" else 2.2,
                        ls="--" if s in ("sphere", "blob") else "-", color=colors[s], label=s)
            if i == 0:
                ax.set_title(f)
            if i == len(metrics) - 1:
                ax.set_xlabel(_UNITS.get(f, "level"))
            if j == 0:
                arrow = "lower" if METRICS[m].direction == "lower" else "higher"
                ax.set_ylabel(f"{m}\n({arrow} = similar)", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(surfaces), fontsize=9,
               bbox_to_anchor=(0.5, 1.0))
    if title:
        fig.suptitle(title, y=0.985 - 0.25 / fig.get_figheight(), fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.7 / fig.get_figheight()))
    path = Path(path)
    fig.savefig(path, dpi=90)
    return path


def _fmt(v: float) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.2f}"


def summary_markdown(summary: dict, surfaces, baseline: str = BASELINE_SURFACE) -> str:
    """Markdown table of the sensitivity ratios (rows = metrics, columns = surfaces)."""
    cols = [s for s in surfaces if s != baseline]
    lines = ["| metric | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for m, rec in summary.items():
        lines.append(f"| {m} | " + " | ".join(_fmt(rec["ratio"].get(s, float("nan")))
                                              for s in cols) + " |")
    return "\n".join(lines)


def write_summary(out_dir, result: dict, summary: dict, command: str = "") -> tuple[Path, Path]:
    """Write ``summary.json`` and ``summary.md`` into ``out_dir``."""
    from brdfdiff.engine import version

    out_dir = Path(out_dir)
    surfaces = result["surfaces"]
    doc = {
        "experiment": "sensitivity (HFM16 Sections 5.1, 5.2, 8; Fig. 15)",
        "brdfdiff": version(),
        "command": command,
        "resolution": result["resolution"],
        "region": result.get("region", "image"),
        "surfaces": surfaces,
        "materials": {m: {"kind": MATERIALS[m][0], "spec": MATERIALS[m][1]}
                      for m in result["materials"]},
        "filters": {f: list(FILTER_LEVELS[f]) for f in result["filters"]},
        "metrics": result["metrics"],
        "skipped_metrics": result["skipped"],
        "tasks": result["tasks"],
        "workers": result["workers"],
        "seconds": round(result["seconds"], 1),
        "definition": (
            "response = |value - identity| (identity: value for identical images; PSNR: display "
            "MSE 10^(-PSNR/10)); ratio(S, m) = mean response on S / mean response on "
            f"{BASELINE_SURFACE}, means over all (material, filter, level > 0)"),
        "sensitivity": summary,
        "visible_fraction": visible_fraction_medians(result["rows"], surfaces),
    }
    jpath = out_dir / "summary.json"
    jpath.write_text(json.dumps(json_safe(doc), indent=2, allow_nan=False) + "\n")
    md = [f"# Sensitivity ratios to the {BASELINE_SURFACE}", ""]
    if command:
        md += [f"Command: `{command}`", ""]
    md += [f"Resolution {result['resolution'][0]}x{result['resolution'][1]}, "
           f"{result['tasks']} (material, filter, level) tasks, {len(result['metrics'])} metrics, "
           f"{result['seconds']:.0f} s with {result['workers']} worker(s), metrics over "
           f"{'the lit pixels' if result.get('region') == 'lit' else 'the whole image'}.", "",
           doc["definition"] + ".", "", summary_markdown(summary, surfaces), "",
           "The median visible_fraction of the degraded pairs (the share of the BRDF "
           "difference in the cells the surface sees, on the pair's own domain: the isotropic "
           "domain when both BRDFs are isotropic, else the 4D onion cells; "
           "brdfdiff.blindspot):", "",
           "| surface | all pairs | pairs on the isotropic domain | pairs on the 4D domain "
           "| isotropic materials | anisotropic materials |", "|---|---|---|---|---|---|"]

    def cell(group):
        return f"{_fmt(group.get('median', float('nan')))} ({group.get('n', 0)})"

    md += [f"| {name} | {cell(v)} | {cell(v['by_domain']['isotropic'])} | "
           f"{cell(v['by_domain']['4d'])} | {cell(v['by_kind'].get('isotropic', {}))} | "
           f"{cell(v['by_kind'].get('anisotropic', {}))} |"
           for name, v in doc["visible_fraction"].items()]
    md += ["", "(medians, with the number of pairs in brackets)"]
    md += [""]
    if result["skipped"]:
        md += ["Skipped metrics: " + "; ".join(f"{k} ({v})" for k, v in
                                                result["skipped"].items()), ""]
    mpath = out_dir / "summary.md"
    mpath.write_text("\n".join(md))
    return jpath, mpath



