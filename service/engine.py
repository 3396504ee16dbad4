"""The comparison engine: the one entry point the CLI, the HTTP service and the gate call.

``compare(reference, test, surfaces, metrics, maps)`` shades both BRDFs on each surface's
direction table (:mod:`brdfdiff.shading`), applies the display transform
(:mod:`brdfdiff.display`), computes the metrics (:mod:`brdfdiff.metrics`) and the difference maps
(:mod:`brdfdiff.maps`), and returns a typed :class:`CompareResult` with a reproducibility record.

Tables come from a :class:`~brdfdiff.table_store.TableStore` (:mod:`brdfdiff.table_store`):
the shipped recipes, built on first use and cached in memory.  The result types are
:mod:`brdfdiff.results`'s.
"""

from __future__ import annotations

import functools
import platform
import time
from importlib import metadata

import numpy as np

from brdfdiff.progress import Progress
from brdfdiff.table_store import TableStore, default_store

from .blindspot import (
    DOMAIN_CELLS,
    DOMAIN_SEEN,
    DomainReference,
    domain_difference_trusted,
    pair_domain,
    pair_domain_trusted,
    table_histograms,
)
from .display import DisplaySettings
from .infra.kernels import ensure_kernels
from .metrics import (
    MetricContext,
    PreparedReference,
    compute_metrics_trusted,
    difference_maps_trusted,
)
from .metrics.domain import DOMAIN_DIFFERENCE_KEY
from .reference_cache import ReferenceCache
from .reproducibility import environment
from .request import CompareRequest
from .results import CompareResult, SurfaceResult
from .shading import ShadingTable, shade
from .surface_choice import choose_surfaces, named_choice

__all__ = [
    "compare",
    "compare_many",
    "batch_workers",
    "MAX_BATCH_WORKERS",
    "render",
    "rank_surfaces",
    "default_reference_cache",
    "version",
    "missing_pixels",
    "MISSING_DATA_RULE",
]


@functools.lru_cache(maxsize=1)
def version() -> str:
    """The installed brdfdiff version (read once: the metadata lookup opens files)."""
    try:
        return metadata.version("brdfdiff")
    except metadata.PackageNotFoundError:  # running from a source tree
        return "0+source"


_DEFAULT_REFERENCE_CACHE = ReferenceCache()


def default_reference_cache() -> ReferenceCache:
    """The process-wide reference cache :func:`compare` uses when given none (256 MiB)."""
    return _DEFAULT_REFERENCE_CACHE


def render(brdf, surface: str, resolution=None, store: TableStore | None = None,
           intensity: float = 1.0):
    """Shade one BRDF on one surface.

    Returns
    -------
    image : ndarray of shape (H, W, 3), float32
        Linear radiance (point light of ``intensity`` W/sr).
    shading_table : ShadingTable
    """
    ensure_kernels("compare")
    store = store or default_store()
    st = store.shading(surface, tuple(resolution) if resolution else None)
    return shade(brdf, st, intensity), st


def compare(
    reference,
    test,
    surfaces=None,
    metrics=None,
    maps=None,
    resolution=None,
    region: str = "image",
    display: DisplaySettings | None = None,
    store: TableStore | None = None,
    reference_cache: ReferenceCache | None = None,
    blind_spot: bool = True,
    blind_spot_measure: str = "log_luminance",
    blind_spot_samples: int = 1,
    implementation: str = "fast",
    blind_spot_domain: str = "auto",
    images_only: bool = False,
    request: CompareRequest | None = None,
) -> CompareResult:
    """Compare two BRDFs on one or more surfaces.

    Parameters
    ----------
    reference, test : brdfdiff.brdf.BRDF
        The reference and the approximation.
    surfaces : list of str, optional
        Table names; default: the one that sees most of the pair's domain, waves-iso for an
        isotropic pair, waves otherwise (:func:`brdfdiff.surface_choice.choose_surfaces`;
        recorded in ``reproducibility["surface_choice"]``).
    metrics : list of str, optional
        Metric names (default :data:`brdfdiff.metrics.DEFAULT_METRICS`).
    maps : list of str, optional
        Difference maps to compute (subset of :data:`MAP_NAMES`; default none).
    resolution : (W, H), optional
        Table size (default: each recipe's size).
    region : {"image", "lit"}
        Metrics over the whole image (as the paper) or over lit pixels only.
    display : DisplaySettings, optional
        Exposure and display transform (default: 99th-percentile luminance of lit reference
        pixels maps to 1, sRGB).
    reference_cache : ReferenceCache, optional
        Where the reference side (render, exposure, display/luma/CIELAB images) of each view is
        kept for later comparisons against the same reference (default:
        :func:`default_reference_cache`; ``ReferenceCache(0)`` disables it).  Results are
        identical with and without it.
    blind_spot : bool
        Also report, per surface, how much of the BRDF difference over the whole domain the
        surface can see (:mod:`brdfdiff.blindspot`; ``SurfaceResult.blind_spot``, and
        ``surfaces.NAME.blind_spot`` in :meth:`CompareResult.to_json`).
    blind_spot_measure : {"log_luminance", "luminance"}
        Its measure (:data:`brdfdiff.blindspot.MEASURES`).
    blind_spot_samples : int
        Its density, the report's ``samples_per_axis``: sub-intervals per axis and cell (n^4
        samples per onion cell, n^3 per box of the isotropic domain).
    blind_spot_domain : {"auto", "4d", "isotropic"}
        Its cells (:func:`brdfdiff.blindspot.pair_domain`): ``"auto"`` counts the 1,183 cells
        of the isotropic domain when both BRDFs are isotropic and the 13^4 onion cells
        otherwise.  The ``domain_error`` metric is integrated on the same domain.  The choice
        and the isotropy of each side are in ``reproducibility["blind_spot"]``.
    images_only : bool
        Compute no metric: the renders, display images, maps and blind-spot report only, the
        same arrays a full compare gives (the service re-creates the images of a kept result
        this way).  ``metrics`` are then ignored and every ``SurfaceResult.metrics`` is empty.
    request : CompareRequest, optional
        The comparison already checked (:class:`brdfdiff.request.CompareRequest`, as the
        service and the gate build it); its fields replace ``surfaces`` through
        ``images_only``.  Otherwise those arguments are checked here, once, by
        :meth:`CompareRequest.build`.
    implementation : {"fast", "reference"}
        Which implementation computes the metrics and maps: ours (default) or the well-kept
        library's (scikit-image, colour-science, flip-evaluator, numpy; see
        :mod:`brdfdiff.metrics`).  Each metric's record says which one ran.

    Raises
    ------
    ValueError
        Unknown metric, map or resolution; LookupError for an unknown surface.

    Notes
    -----
    Nothing in the calling process is changed.  The ``brdfdiff`` command and service set the C
    heap's mmap and trim thresholds at start (image buffers are then reused between compares,
    not faulted in afresh: :func:`brdfdiff.infra.allocator.tune_allocator`); a library
    caller that compares in a loop may call that function itself.
    """
    ensure_kernels("compare")  # without prebuilt kernels for this machine: compiled, said
    store = store or default_store()
    cache = reference_cache if reference_cache is not None else _DEFAULT_REFERENCE_CACHE
    display = display or DisplaySettings()
    if request is None:  # the Python API's edge: checked here, once
        request = CompareRequest.build(
            surfaces=surfaces, metrics=metrics, maps=maps, resolution=resolution, region=region,
            implementation=implementation, blind_spot=blind_spot,
            blind_spot_measure=blind_spot_measure, blind_spot_samples=blind_spot_samples,
            blind_spot_domain=blind_spot_domain, images_only=images_only,
            known_surfaces=store.servable_names)
    # from here on only the request's fields, checked once (brdfdiff.request), are read
    domain, isotropy = pair_domain_trusted(reference, test, request.blind_spot_domain)
    if request.surfaces:
        names, surface_choice = list(request.surfaces), named_choice(request.surfaces)
    else:  # none named: the one that sees most of this pair's domain
        chosen, surface_choice = choose_surfaces(domain, store.servable_names())
        names = list(chosen)
    difference = None
    if request.blind_spot or "domain_error" in request.metrics:
        t0 = time.perf_counter()
        difference = _domain_difference(reference, test, request.blind_spot_measure,
                                        request.blind_spot_samples, cache, domain)
        blind_spot_ms = 1e3 * (time.perf_counter() - t0)
    results: dict[str, SurfaceResult] = {}
    tables_record = {}
    metric_records = {}
    for name in names:
        timings = {}
        t0 = time.perf_counter()
        table, views = store.table_and_views(name, request.resolution)
        timings["table"] = 1e3 * (time.perf_counter() - t0)
        per_view = [_compare_view(reference, test, st, k, request, display, timings, cache,
                                  difference)
                    for k, st in enumerate(views)]
        record = {
            "name": name,
            "width": table.width,
            "height": table.height,
            "content_digest": table.digest,
            "coverage_4d": float(table.attrs["coverage_4d"]),
            "coverage_iso": float(table.attrs["coverage_iso"]),
            "dark_fraction": float(table.attrs["dark_fraction"]),
            "lit_pixels": int(sum(st.index.size for st in views)),
        }
        if len(views) > 1:
            record["views"] = len(views)
            record["aggregate"] = "mean over the views of each metric"
        tables_record[name] = record
        first = per_view[0]["out"]
        metric_records[name] = {"metrics": first["metrics"], "display": first["display"],
                                "skipped": first["skipped"]}
        if len(views) > 1:
            metric_records[name]["display_views"] = [v["out"]["display"] for v in per_view]
        values = {k: float(np.mean([v["out"]["values"][k] for v in per_view]))
                  for k in first["values"]}

        tiled = {key: _stack_rows([v[key] for v in per_view])
                 for key in ("ref", "test", "ref_disp", "test_disp")}
        missing = _missing_record(per_view)
        metric_records[name]["missing_data"] = missing
        results[name] = SurfaceResult(
            name=name, metrics=values, metric_info=first["metrics"],
            maps={m: _stack_rows([v["maps"][m] for v in per_view]) for m in request.maps},
            reference_linear=tiled["ref"], test_linear=tiled["test"],
            reference_display=tiled["ref_disp"], test_display=tiled["test_disp"],
            timings_ms=timings, table=record,
            views=[v["out"]["values"] for v in per_view] if len(views) > 1 else [],
            missing_pixels=missing["pixels"],
            missing_mask=None if not missing["pixels"] else
            _stack_rows([v["excluded"] if v["excluded"] is not None else
                         np.zeros(v["ref"].shape[:2], bool) for v in per_view]),
        )
        if request.blind_spot:
            t0 = time.perf_counter()
            results[name].blind_spot = difference.report(table_histograms(table, domain))
            timings["blind_spot"] = blind_spot_ms + 1e3 * (time.perf_counter() - t0)
            blind_spot_ms = 0.0  # the domain integral is computed once for all surfaces
    repro = {
        "brdfdiff": version(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "environment": environment(),
        "region": request.region,
        "implementation": request.implementation,
        "display": display.as_dict(),
        "shading": "L = f_r cos(theta_i) I / d^2, I = 1 W/sr; 0 at background and dark pixels",
        "surface_choice": surface_choice,
        "tables": tables_record,
        "metrics": metric_records,
    }
    if request.blind_spot:
        repro["blind_spot"] = {
            "measure": difference.measure, "domain": domain,
            "samples_per_cell": request.blind_spot_samples ** (4 if domain == "4d" else 3),
            "cells": DOMAIN_CELLS[domain], "seen": DOMAIN_SEEN[domain],
            "isotropy": isotropy, "module": "brdfdiff.blindspot"}
    return CompareResult(
        reference=_describe(reference), test=_describe(test), surfaces=results,
        reproducibility=repro,
    )


def compare_many(reference, tests, reference_cache: ReferenceCache | None = None, *,
                 workers: int | None = 1, on_done=None, **options) -> list[CompareResult]:
    """Compare one reference with several tests, in order: :func:`compare` for each test.

    The reference side (its render, display, luma and CIELAB images per view, and the
    blind-spot domain reference) is prepared once and reused for every test, even when
    ``reference_cache`` is disabled (a private cache then lives for this call).  Each result is
    the one :func:`compare` gives for that pair.

    Parameters
    ----------
    reference : brdfdiff.brdf.BRDF
    tests : sequence of brdfdiff.brdf.BRDF
    reference_cache : ReferenceCache, optional
        As for :func:`compare`.
    workers : int or None
        Tests compared at once (default 1: one after the other, on the calling thread).
        None: :func:`batch_workers` (two where numba may use two threads or more).  With
        ``w > 1`` the first test is compared alone (it prepares the reference side), then the
        others on ``w`` threads, each holding numba's kernels to its share of the caller's
        threads (``numba.get_num_threads() // w``, at least 1); the results do not depend on
        it (every kernel gives the same values on any number of threads).
    on_done : callable, optional
        ``on_done(k)`` is called on the calling thread once test ``k`` and every test before
        it are done, in the order of ``tests`` (a progress bar steps there).
    **options
        The other keyword arguments of :func:`compare` (surfaces, metrics, maps, resolution,
        region, display, store, blind_spot, blind_spot_measure, blind_spot_samples,
        blind_spot_domain, implementation, request).

    Returns
    -------
    list of CompareResult
        One per test, in the order of ``tests``.

    Raises
    ------
    Exception
        The first failing test's error (by position), with a note naming it (``tests[k]``);
        the tests not yet started are not compared.
    """
    tests = list(tests)
    cache = reference_cache if reference_cache is not None else _DEFAULT_REFERENCE_CACHE
    if cache.max_bytes == 0 and len(tests) > 1:
        cache = ReferenceCache()
    workers = batch_workers() if workers is None else int(workers)
    workers = max(1, min(workers, len(tests) - 1))
    done = on_done or (lambda k: None)

    def one(k: int, threads: int | None = None) -> CompareResult:
        try:
            if threads is None:
                return compare(reference, tests[k], reference_cache=cache, **options)
            import numba

            before = numba.get_num_threads()  # per thread: this worker's, restored after
            numba.set_num_threads(threads)
            try:
                return compare(reference, tests[k], reference_cache=cache, **options)
            finally:
                numba.set_num_threads(before)
        except Exception as exc:
            exc.add_note(f"brdfdiff: while comparing the reference with tests[{k}]")
            raise

    results: list[CompareResult] = []
    if workers == 1:
        for k in range(len(tests)):
            results.append(one(k))
            done(k)
        return results
    from concurrent.futures import ThreadPoolExecutor

    import numba

    threads = max(1, numba.get_num_threads() // workers)
    results.append(one(0))  # alone, with the caller's threads: the reference side is prepared
    done(0)
    with ThreadPoolExecutor(workers, thread_name_prefix="brdfdiff-compare") as pool:
        futures = [pool.submit(one, k, threads) for k in range(1, len(tests))]
        try:
            for k, future in enumerate(futures, 1):
                results.append(future.result())
                done(k)
        except BaseException:  # the first failure by position, or an interrupt: stop there
            for future in futures:
                future.cancel()
            raise
    return results


#: Most tests :func:`compare_many` compares at once when asked to choose (``workers=None``).
MAX_BATCH_WORKERS = 2


def batch_workers() -> int:
    """Tests :func:`compare_many` compares at once by default (``workers=None``).

    Returns
    -------
    int
        ``min(MAX_BATCH_WORKERS, numba.get_num_threads())``: two on a machine of two cores or
        more, where numba may use them (its count in the calling thread, e.g. a service
        worker's share), else 1.

    Notes
    -----
    On the 2-core reference machine 20 tests at 640x480 two at a time, one numba thread each,
    take 0.44-0.61 of the time of 20 compares one after the other on two threads
    (``bench/bench_batch_api.py``): a test's kernels are short (about 50 ms a test) and two
    threads sharing each one lose more to starting, joining and waiting for each other than
    they gain, while two tests side by side keep both cores busy (numba's parallel regions
    release the GIL).
    """
    import numba

    return max(1, min(MAX_BATCH_WORKERS, numba.get_num_threads()))


def rank_surfaces(reference, test, surfaces=None, resolution=None,
                  store: TableStore | None = None, measure: str = "log_luminance",
                  samples_per_axis: int = 1, reference_cache: ReferenceCache | None = None,
                  domain: str = "auto") -> list[dict]:
    """Every table and stack ranked by how much of this pair's difference it sees.

    No rendering: one domain integral (:func:`brdfdiff.blindspot.domain_difference`) and each
    table's onion histogram.

    Parameters
    ----------
    reference, test : BRDF
    surfaces : list of str, optional
        Tables to rank (default: every one the store knows, stacks included).
    resolution : (W, H), optional
    store, reference_cache
        As for :func:`compare`.
    measure, samples_per_axis
        The blind-spot measure and density (as ``blind_spot_measure`` and
        ``blind_spot_samples`` of :func:`compare`).
    domain : {"auto", "4d", "isotropic"}
        The blind-spot domain (as ``blind_spot_domain`` of :func:`compare`).

    Returns
    -------
    list of dict
        ``{"surface", "views", "domain", "coverage", "coverage_4d", "coverage_iso",
        "visible_fraction", "seen_error", "unseen_regions", "domain_error", "reason"}``,
        highest visible_fraction first (ties by ``coverage``, the coverage of the report's
        domain).
    """
    store = store or default_store()
    cache = reference_cache if reference_cache is not None else _DEFAULT_REFERENCE_CACHE
    names = list(surfaces or store.names())
    for s in names:
        store.recipe(s)
    size = tuple(int(v) for v in resolution) if resolution else None
    domain, _ = pair_domain(reference, test, domain)
    difference = _domain_difference(reference, test, measure, samples_per_axis, cache, domain)
    coverage_key = "coverage_4d" if domain == "4d" else "coverage_iso"
    rows = []

    # each table is read, or built on first use (seconds each): said, with a bar
    with Progress("ranking surfaces", len(names), "surface") as bar:
        for name in names:
            table = store.get(name, size)
            rows.append(_rank_row(name, table, difference, domain, coverage_key))
            bar.step(name)
    rows.sort(key=lambda r: (-(r["visible_fraction"] or 0.0), -r["coverage"]))
    return rows


def _rank_row(name, table, difference, domain: str, coverage_key: str) -> dict:
    """One row of :func:`rank_surfaces`."""
    rep = difference.report(table_histograms(table, domain))
    return {"surface": name, "views": len(getattr(table, "views", [])) or 1,
            "domain": domain, "coverage": float(table.attrs[coverage_key]),
            "coverage_4d": float(table.attrs["coverage_4d"]),
            "coverage_iso": float(table.attrs["coverage_iso"]),
            "visible_fraction": rep.visible_fraction, "seen_error": rep.seen_error,
            "unseen_regions": rep.unseen_regions, "domain_error": rep.domain_error,
            "reason": rep.reason}


def _domain_difference(reference, test, measure: str, samples_per_axis: int,
                       cache: ReferenceCache, domain: str = "4d"):
    """The blind-spot domain difference, with the reference side from the reference cache."""
    side = cache.get(DomainReference.key_for(reference, samples_per_axis, measure, domain),
                     lambda: DomainReference.from_brdf(reference, samples_per_axis, measure,
                                                       domain))
    return domain_difference_trusted(None, test, samples_per_axis, measure, side, domain)


def _stack_rows(images: list) -> np.ndarray:
    """The views' images stacked vertically (a single view is returned as is, not copied)."""
    return images[0] if len(images) == 1 else np.concatenate(images, axis=0)


def _reference_key(reference, st: ShadingTable, view: int, display: DisplaySettings):
    key = reference.cache_key() if hasattr(reference, "cache_key") else None
    if key is None:
        return None
    cls = type(reference)
    return ((cls.__module__, cls.__qualname__), key, st.shading_digest, st.shape, view,
            repr(sorted(display.as_dict().items())), 1.0)


#: The rule for samples a measured file does not have (README, "Missing measurements"; in
#: every result's ``reproducibility.metrics.NAME.missing_data.rule``).
MISSING_DATA_RULE = (
    "pixels whose BRDF lookup hits a missing measurement (a negative MERL bin) in the reference "
    "or the test are left out of every metric, statistic and pixel rule of both images (as "
    "pixels outside the region), and of the exposure when the reference misses them; both "
    "renders are 0 there, so a window of ssim, ms_ssim, c_ssim or flip that covers them reads "
    "0 in both images; the maps hold what those 0 pixels give (as background pixels) and the "
    "written map files mark them (EXR NaN, PNG no-data grey)")


def missing_pixels(brdf, st: ShadingTable) -> np.ndarray | None:
    """The pixels of a shading table whose lookup in ``brdf`` hits a missing measurement.

    Asks the BRDF's ``missing_samples(theta_i, phi_i, theta_o, phi_o)`` (bool (N,) or None;
    :meth:`brdfdiff.brdf.MERLBRDF.missing_samples`); a BRDF without that method, or whose file
    has no missing sample, costs one attribute lookup and gives None.

    Parameters
    ----------
    brdf : BRDF or any BRDF form :func:`compare` takes
    st : ShadingTable

    Returns
    -------
    ndarray of bool, shape (H, W), or None
        True at lit pixels without a measurement; None when there is none.
    """
    fn = getattr(brdf, "missing_samples", None)
    if fn is None or not st.index.size:
        return None
    hit = fn(st.theta_i, st.phi_i, st.theta_v, st.phi_v)
    if hit is None:
        return None
    hit = np.asarray(hit, dtype=bool)
    if not hit.any():
        return None
    out = np.zeros(st.shape[0] * st.shape[1], bool)
    out[st.index[hit]] = True
    return out.reshape(st.shape)


def _missing_record(per_view: list) -> dict:
    """``{"pixels", "reference_pixels", "test_pixels", "rule"}`` summed over the views."""
    return {"pixels": int(sum(v["missing"][0] for v in per_view)),
            "reference_pixels": int(sum(v["missing"][1] for v in per_view)),
            "test_pixels": int(sum(v["missing"][2] for v in per_view)),
            "rule": MISSING_DATA_RULE}


def _prepare_reference(reference, st: ShadingTable, display: DisplaySettings):
    image = shade(reference, st)
    missing = missing_pixels(reference, st)
    if missing is not None:
        image[missing] = 0.0  # no measurement: 0 (MISSING_DATA_RULE), whatever the BRDF read
    prepared = PreparedReference(image, st.lit_mask, display, missing=missing)
    prepared.display_lab()  # computed now, so the cached entry's size is final
    return prepared


def _compare_view(reference, test, st, view, request: CompareRequest, display, timings,
                  cache: ReferenceCache, difference=None) -> dict:
    """Shade both BRDFs on one view and compute its metrics and maps (timings accumulate)."""
    t0 = time.perf_counter()
    prepared = cache.get(_reference_key(reference, st, view, display),
                         lambda: _prepare_reference(reference, st, display))
    t1 = time.perf_counter()
    test_img = shade(test, st)
    # no measurement in either BRDF: left out (MISSING_DATA_RULE); None, nothing to do, when
    # neither BRDF misses a sample (a measured file without missing bins, analytic models)
    test_missing = missing_pixels(test, st)
    ref_missing = prepared.missing
    excluded = ref_missing
    if test_missing is not None:
        test_img[test_missing] = 0.0
        excluded = test_missing if ref_missing is None else ref_missing | test_missing
        extra = test_missing if ref_missing is None else test_missing & ~ref_missing
        if extra.any():  # the test misses pixels the reference has: 0 in both images
            prepared = prepared.blanked(extra)
    if ref_missing is not None:
        test_img[ref_missing] = 0.0
    ref_img = prepared.linear
    t2 = time.perf_counter()
    # "reference": shading and display conversion of the reference (~0 when cached)
    timings["reference"] = timings.get("reference", 0.0) + 1e3 * (t1 - t0)
    timings["shade"] = timings.get("shade", 0.0) + 1e3 * (t2 - t1)
    t0 = time.perf_counter()
    ctx = MetricContext.from_prepared(prepared, test_img, request.region, excluded)
    if difference is not None:  # the BRDF-domain metric (domain_error) reads it
        ctx.memo(DOMAIN_DIFFERENCE_KEY, lambda: difference)
    out = compute_metrics_trusted(ctx, request.metrics, request.implementation)
    timings["metrics"] = timings.get("metrics", 0.0) + 1e3 * (time.perf_counter() - t0)
    t0 = time.perf_counter()
    map_arrays = (difference_maps_trusted(ctx, request.maps, request.implementation)
                  if request.maps else {})
    ref_disp, test_disp, _ = ctx.display
    timings["maps"] = timings.get("maps", 0.0) + 1e3 * (time.perf_counter() - t0)
    counts = (ctx.missing_pixels,
              0 if ref_missing is None else int(np.count_nonzero(ref_missing)),
              0 if test_missing is None else int(np.count_nonzero(test_missing)))
    return {"ref": ref_img, "test": test_img, "ref_disp": ref_disp, "test_disp": test_disp,
            "maps": map_arrays, "out": out, "excluded": ctx.excluded, "missing": counts}


def _describe(brdf) -> dict:
    try:
        return brdf.describe()
    except AttributeError:
        return {"name": getattr(brdf, "name", type(brdf).__name__)}
