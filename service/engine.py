"""The comparison engine: the one entry point the CLI, the HTTP service and the gate call.

``compare(reference, test, surfaces, metrics, maps)`` shades both BRDFs on each surface's
direction table (:mod:`brdfdiff.shading`), applies the display transform
(:mod:`brdfdiff.display`), computes the metrics (:mod:`brdfdiff.metrics`) and the difference maps
(:mod:`brdfdiff.maps`), and returns a typed :class:`CompareResult` with a reproducibility record.

Tables come from a :class:`TableStore`: the shipped recipes, built on first use and cached in
memory.
"""

from __future__ import annotations

import functools
import logging
import platform
import threading
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

from brdfdiff.precompute.recipes import shipped_recipes, shipped_stacks, tables_dir
from brdfdiff.precompute.render import RENDERER_VERSION
from brdfdiff.precompute.stackfile import StackTable, build_to_file, read_stack_table
from brdfdiff.precompute.tablefiles import mismatch, table_file_name
from brdfdiff.precompute.tables import LoadedTable, TableError, read_table

from .display import DisplaySettings
from .validate import MAX_SIDE
from .maps import MAP_NAMES, difference_maps
from .json_safe import json_float, json_safe
from .reproducibility import environment
from .request import DEFAULT_SURFACES, CompareRequest
from .metrics.domain import DOMAIN_DIFFERENCE_KEY
from .metrics import DEFAULT_METRICS, MetricContext, PreparedReference, compute_metrics
from .reference_cache import ReferenceCache
from .shading import ShadingTable, shade
from brdfdiff.errors import InvalidInput, NotFound

_log = logging.getLogger("brdfdiff.tables")

__all__ = [
    "TableStore",
    "StackTable",
    "SurfaceResult",
    "CompareResult",
    "compare",
    "compare_many",
    "render",
    "rank_surfaces",
    "ReferenceCache",
    "default_reference_cache",
    "DEFAULT_SURFACES",
    "DEFAULT_MAPS",
    "DEFAULT_METRICS",
    "MAP_NAMES",
    "version",
]

#: Maps computed when none are named.  (DEFAULT_SURFACES, the surfaces compared when none
#: are named, surface2 as the paper recommends for metrics in Sec. 9, is brdfdiff.request's.)
DEFAULT_MAPS: tuple[str, ...] = ()


@functools.lru_cache(maxsize=1)
def version() -> str:
    """The installed brdfdiff version (read once: the metadata lookup opens files)."""
    try:
        return metadata.version("brdfdiff")
    except metadata.PackageNotFoundError:  # running from a source tree
        return "0+source"


class TableStore:
    """Direction tables by name and size, built from the recipes when missing.

    Parameters
    ----------
    directory : path, optional
        Where built tables live (default :func:`brdfdiff.precompute.userdirs.tables_dir`: the
        user cache or ``$BRDFDIFF_TABLES``).  The table ``NAME`` at ``W`` x ``H`` is the file
        ``NAME@WxH.h5`` (:mod:`brdfdiff.precompute.tablefiles`).
    build_missing : bool
        Build (and write) a table that is not on disk, or whose file does not match (another
        size, renderer version or recipe: reported with a warning, then replaced); otherwise
        raise ``LookupError`` saying why.
    log : callable, optional
        Called with a progress line when a table is built.
    """

    def __init__(self, directory=None, build_missing: bool = True, log=None):
        self.directory = Path(directory) if directory else tables_dir()
        self.build_missing = build_missing
        self.log = log
        self._recipes = shipped_recipes()
        self._stacks = shipped_stacks()
        self._lock = threading.Lock()
        self._building: dict[tuple[str, int, int], threading.Lock] = {}  # one per table
        self._tables: dict[tuple[str, int, int], LoadedTable | StackTable] = {}
        self._shading: dict[tuple[str, int, int], ShadingTable] = {}
        self._view_shading: dict[tuple[str, int, int], list[ShadingTable]] = {}

    def names(self) -> list[str]:
        """Names of every table the store can provide: one per recipe, then the stacks."""
        return list(self._recipes) + list(self._stacks)

    def is_stack(self, name: str) -> bool:
        return name in self._stacks

    def recipe(self, name: str):
        """The :class:`~brdfdiff.precompute.build.Recipe` (or :class:`StackRecipe`) ``name``."""
        if name in self._recipes:
            return self._recipes[name]
        if name in self._stacks:
            return self._stacks[name]
        raise NotFound(f"unknown surface {name!r}; available: {', '.join(self.names())}",
                       kind="surface")

    def default_size(self, name: str) -> tuple[int, int]:
        r = self.recipe(name)
        return r.width, r.height

    def path(self, name: str, size: tuple[int, int] | None = None) -> Path:
        """File of the table ``name`` at ``size`` (W, H; default the recipe's):
        ``NAME@WxH.h5`` (:func:`brdfdiff.precompute.tablefiles.table_file_name`, the one
        naming rule); names come only from the recipes."""
        r = self.recipe(name)
        w, h = size or (r.width, r.height)
        return self.directory / table_file_name(r.name, w, h)

    def add(self, name: str, table, size: tuple[int, int] | None = None) -> None:
        """Serve ``table`` (a :class:`~brdfdiff.precompute.tables.LoadedTable`, in memory) as
        ``name`` at ``size`` (default: the table's own), instead of reading or building it.
        For tests and the warm-up's synthetic table; ``name`` must be a known recipe."""
        key = self._key(name, size or (table.width, table.height))
        with self._lock:
            self._tables[key] = table
            self._shading.pop(key, None)
            self._view_shading.pop(key, None)

    def _key(self, name, size):
        r = self.recipe(name)
        w, h = size or (r.width, r.height)
        if not (0 < w <= MAX_SIDE and 0 < h <= MAX_SIDE):
            raise InvalidInput(f"resolution {w}x{h} outside 1..{MAX_SIDE}")
        return (r.name, int(w), int(h))

    def get(self, name: str, size: tuple[int, int] | None = None, stop=None) -> LoadedTable:
        """The table ``name`` at ``size``, reading or building it once.

        A build holds only that table's lock: lookups of other tables (and the service's
        requests on them) go on while a stack is built in the background.  ``stop`` (a
        :class:`threading.Event`) is checked between the views of a stack build: once set,
        :class:`brdfdiff.precompute.stackfile.BuildStopped` is raised and nothing is written.
        """
        key = self._key(name, size)
        with self._lock:
            table = self._tables.get(key)
            if table is not None:
                return table
            build_lock = self._building.setdefault(key, threading.Lock())
        with build_lock:
            with self._lock:
                table = self._tables.get(key)
            if table is None:
                table = self._load_or_build(*key, stop=stop)
                with self._lock:
                    self._tables[key] = table
            return table

    def shading(self, name: str, size: tuple[int, int] | None = None) -> ShadingTable:
        """Lit pixels of the table, ready to shade (a stack: its views stacked vertically)."""
        key = self._key(name, size)
        table = self.get(name, size)
        with self._lock:
            st = self._shading.get(key)
            if st is None:
                st = ShadingTable.from_arrays(table.data, name=table.name, digest=table.digest)
                self._shading[key] = st
            return st

    def view_shadings(self, name: str, size: tuple[int, int] | None = None) -> list[ShadingTable]:
        """One :class:`ShadingTable` per view: ``[shading(name)]`` for a single table."""
        if not self.is_stack(name):
            return [self.shading(name, size)]
        key = self._key(name, size)
        table = self.get(name, size)
        with self._lock:
            views = self._view_shading.get(key)
            if views is None:
                views = [ShadingTable.from_table(v) for v in table.views]
                self._view_shading[key] = views
            return views

    def check_file(self, name: str, size: tuple[int, int] | None = None):
        """Read the file of ``name`` at ``size`` and say whether it may serve.

        Returns
        -------
        (table, reasons) : (LoadedTable or StackTable or None, list of str)
            ``table`` is None when there is no file or it cannot be read (``reasons`` then
            says why, or is empty for no file).  A table read with reasons does not serve:
            another size, renderer version or recipe (:func:`~brdfdiff.precompute.tablefiles.
            mismatch`).  A store that may not build accepts a table of another renderer
            version (it has nothing better).
        """
        w, h = size or self.default_size(name)
        path = self.path(name, (w, h))
        if not path.is_file():
            return None, []
        try:
            table = self._read(name, path)
        except (TableError, KeyError, OSError) as exc:
            return None, [f"it cannot be read ({exc})"]
        current = RENDERER_VERSION if self.build_missing else None
        return table, mismatch(table, self.recipe(name).with_size(w, h), current)

    def _load_or_build(self, name: str, w: int, h: int, stop=None) -> LoadedTable | StackTable:
        path = self.path(name, (w, h))
        table, reasons = self.check_file(name, (w, h))
        if table is not None and not reasons:
            return table
        what = "stack" if self.is_stack(name) else "table"
        if reasons:
            note = f"{path}: not used, {'; '.join(reasons)}"
            if not self.build_missing:
                raise NotFound(f"{what} {name} {w}x{h}: {note}")
            _log.warning("%s; rebuilding it (the file is replaced)", note)
            if self.log:
                self.log(f"replacing {path}: {'; '.join(reasons)}")
        elif not self.build_missing:
            raise NotFound(f"{what} {name} {w}x{h} is not built ({path})")
        recipe = self.recipe(name).with_size(w, h)
        t0 = time.perf_counter()
        self.directory.mkdir(parents=True, exist_ok=True)
        done = build_to_file(recipe, path, stop=stop)
        if self.log:
            views = f" ({done['views']} views)" if self.is_stack(name) else ""
            self.log(f"built {what} {name}{views} {w}x{h} in "
                     f"{time.perf_counter() - t0:.2f} s -> {path}")
        return self._read(name, path)

    def _read(self, name: str, path: Path) -> LoadedTable | StackTable:
        return read_stack_table(path, name) if self.is_stack(name) else read_table(path)

    def ensure_all(self) -> None:
        """Load or build every shipped table at its recipe size."""
        for name in self._recipes:
            self.get(name)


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




_DEFAULT_STORE: TableStore | None = None
_STORE_LOCK = threading.Lock()


def default_store() -> TableStore:
    global _DEFAULT_STORE
    with _STORE_LOCK:
        if _DEFAULT_STORE is None:
            _DEFAULT_STORE = TableStore()
        return _DEFAULT_STORE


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
        Table names (default :data:`DEFAULT_SURFACES`).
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
        Its density: samples per axis and cell (n^4 samples per onion cell, n^3 per box of
        the isotropic domain).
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
    not faulted in afresh: :func:`brdfdiff.precompute.allocator.tune_allocator`); a library
    caller that compares in a loop may call that function itself.
    """
    store = store or default_store()
    cache = reference_cache if reference_cache is not None else _DEFAULT_REFERENCE_CACHE
    display = display or DisplaySettings()
    if request is None:
        request = CompareRequest.build(
            surfaces=surfaces, metrics=metrics, maps=maps, resolution=resolution, region=region,
            implementation=implementation, blind_spot=blind_spot,
            blind_spot_measure=blind_spot_measure, blind_spot_samples=blind_spot_samples,
            blind_spot_domain=blind_spot_domain, images_only=images_only,
            known_surfaces=store.names)
    # from here on the request's fields, checked once (brdfdiff.request)
    surfaces, metrics, maps = list(request.surfaces), list(request.metrics), list(request.maps)
    size, region, implementation = request.resolution, request.region, request.implementation
    blind_spot, blind_spot_measure = request.blind_spot, request.blind_spot_measure
    blind_spot_samples, blind_spot_domain = request.blind_spot_samples, request.blind_spot_domain
    from .blindspot import pair_domain

    domain, isotropy = pair_domain(reference, test, blind_spot_domain)
    difference = None
    if blind_spot or "domain_error" in metrics:
        t0 = time.perf_counter()
        difference = _domain_difference(reference, test, blind_spot_measure,
                                        blind_spot_samples, cache, domain)
        blind_spot_ms = 1e3 * (time.perf_counter() - t0)
    results: dict[str, SurfaceResult] = {}
    tables_record = {}
    metric_records = {}
    for name in surfaces:
        timings = {}
        t0 = time.perf_counter()
        views = store.view_shadings(name, size)
        table = store.get(name, size)
        timings["table"] = 1e3 * (time.perf_counter() - t0)
        per_view = []
        for k, st in enumerate(views):
            per_view.append(_compare_view(reference, test, st, k, metrics, maps, region,
                                          display, timings, cache, implementation,
                                          difference))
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
        results[name] = SurfaceResult(
            name=name, metrics=values, metric_info=first["metrics"],
            maps={m: _stack_rows([v["maps"][m] for v in per_view]) for m in maps},
            reference_linear=tiled["ref"], test_linear=tiled["test"],
            reference_display=tiled["ref_disp"], test_display=tiled["test_disp"],
            timings_ms=timings, table=record,
            views=[v["out"]["values"] for v in per_view] if len(views) > 1 else [],
        )
        if blind_spot:
            t0 = time.perf_counter()
            results[name].blind_spot = difference.report(_histograms(table, domain))
            timings["blind_spot"] = blind_spot_ms + 1e3 * (time.perf_counter() - t0)
            blind_spot_ms = 0.0  # the domain integral is computed once for all surfaces
    repro = {
        "brdfdiff": version(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "environment": environment(),
        "region": region,
        "implementation": implementation,
        "display": display.as_dict(),
        "shading": "L = f_r cos(theta_i) I / d^2, I = 1 W/sr; 0 at background and dark pixels",
        "tables": tables_record,
        "metrics": metric_records,
    }
    if blind_spot:
        repro["blind_spot"] = {
            "measure": difference.measure, "domain": domain,
            "samples_per_cell": blind_spot_samples ** (4 if domain == "4d" else 3),
            "cells": _DOMAIN_CELLS[domain], "seen": _DOMAIN_SEEN[domain],
            "isotropy": isotropy, "module": "brdfdiff.blindspot"}
    return CompareResult(
        reference=_describe(reference), test=_describe(test), surfaces=results,
        reproducibility=repro,
    )


def compare_many(reference, tests, reference_cache: ReferenceCache | None = None,
                 **options) -> list[CompareResult]:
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
    **options
        The other keyword arguments of :func:`compare` (surfaces, metrics, maps, resolution,
        region, display, store, blind_spot, blind_spot_measure, blind_spot_samples,
        blind_spot_domain, implementation).

    Returns
    -------
    list of CompareResult
        One per test, in the order of ``tests``.
    """
    cache = reference_cache if reference_cache is not None else _DEFAULT_REFERENCE_CACHE
    if cache.max_bytes == 0 and len(tests) > 1:
        cache = ReferenceCache()
    return [compare(reference, t, reference_cache=cache, **options) for t in tests]


#: How each blind-spot domain's cells are defined and seen (the reproducibility record).
_DOMAIN_CELLS = {
    "4d": "13^4 onion-slice cells of coverage_4d (tables/FORMAT.md)",
    "isotropic": "1,183 cells [theta_lo, theta_hi, dphi] of coverage_iso (tables/FORMAT.md)"}
_DOMAIN_SEEN = {"4d": "onion_histogram > 0 (a stack: any view)",
                "isotropic": "iso_histogram > 0 (a stack: any view)"}


def rank_surfaces(reference, test, surfaces=None, resolution=None,
                  store: TableStore | None = None, measure: str = "log_luminance",
                  samples: int = 1, reference_cache: ReferenceCache | None = None,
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
    measure, samples
        The blind-spot measure and density.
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
    from .blindspot import pair_domain

    domain, _ = pair_domain(reference, test, domain)
    difference = _domain_difference(reference, test, measure, samples, cache, domain)
    coverage_key = "coverage_4d" if domain == "4d" else "coverage_iso"
    rows = []
    for name in names:
        table = store.get(name, size)
        rep = difference.report(_histograms(table, domain))
        rows.append({"surface": name, "views": len(getattr(table, "views", [])) or 1,
                     "domain": domain, "coverage": float(table.attrs[coverage_key]),
                     "coverage_4d": float(table.attrs["coverage_4d"]),
                     "coverage_iso": float(table.attrs["coverage_iso"]),
                     "visible_fraction": rep.visible_fraction, "seen_error": rep.seen_error,
                     "unseen_regions": rep.unseen_regions, "domain_error": rep.domain_error,
                     "reason": rep.reason})
    rows.sort(key=lambda r: (-(r["visible_fraction"] or 0.0), -r["coverage"]))
    return rows


def _histograms(table, domain: str = "4d"):
    """The histogram(s) that say which cells of ``domain`` a table (or each view of a stack)
    sees: ``onion_histogram`` (4D) or ``iso_histogram`` (isotropic)."""
    key = "onion_histogram" if domain == "4d" else "iso_histogram"
    views = getattr(table, "views", None)
    if views:
        return [v.data[key] for v in views]
    return table.data[key]


def _domain_difference(reference, test, measure: str, samples: int, cache: ReferenceCache,
                       domain: str = "4d"):
    """The blind-spot domain difference, with the reference side from the reference cache."""
    from .blindspot import DomainReference, domain_difference

    side = cache.get(DomainReference.key_for(reference, samples, measure, domain),
                     lambda: DomainReference.from_brdf(reference, samples, measure, domain))
    return domain_difference(None, test, samples, measure, reference_side=side, domain=domain)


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


def _prepare_reference(reference, st: ShadingTable, display: DisplaySettings):
    prepared = PreparedReference(shade(reference, st), st.lit_mask, display)
    prepared.display_lab()  # computed now, so the cached entry's size is final
    return prepared


def _compare_view(reference, test, st, view, metrics, maps, region, display, timings,
                  cache: ReferenceCache, implementation: str = "fast",
                  difference=None) -> dict:
    """Shade both BRDFs on one view and compute its metrics and maps (timings accumulate)."""
    t0 = time.perf_counter()
    prepared = cache.get(_reference_key(reference, st, view, display),
                         lambda: _prepare_reference(reference, st, display))
    ref_img = prepared.linear
    t1 = time.perf_counter()
    test_img = shade(test, st)
    t2 = time.perf_counter()
    # "reference": shading and display conversion of the reference (~0 when cached)
    timings["reference"] = timings.get("reference", 0.0) + 1e3 * (t1 - t0)
    timings["shade"] = timings.get("shade", 0.0) + 1e3 * (t2 - t1)
    t0 = time.perf_counter()
    ctx = MetricContext.from_prepared(prepared, test_img, region)
    if difference is not None:  # the BRDF-domain metric (domain_error) reads it
        ctx.memo(DOMAIN_DIFFERENCE_KEY, lambda: difference)
    out = compute_metrics(ctx, metrics, implementation)
    timings["metrics"] = timings.get("metrics", 0.0) + 1e3 * (time.perf_counter() - t0)
    t0 = time.perf_counter()
    map_arrays = difference_maps(ctx, maps, implementation) if maps else {}
    ref_disp, test_disp, _ = ctx.display
    timings["maps"] = timings.get("maps", 0.0) + 1e3 * (time.perf_counter() - t0)
    return {"ref": ref_img, "test": test_img, "ref_disp": ref_disp, "test_disp": test_disp,
            "maps": map_arrays, "out": out}


def _describe(brdf) -> dict:
    try:
        return brdf.describe()
    except AttributeError:
        return {"name": getattr(brdf, "name", type(brdf).__name__)}
