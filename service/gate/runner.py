"""Run a gate: compare every pair (through the execution seam,
:mod:`brdfdiff.infra.executors`), apply the rules and the baseline, and collect a
:class:`GateReport`.

The worker function :func:`run_pair` is picklable and pure: it takes both BRDFs and the
direction tables from the run's :class:`GateShared` (loaded once in the calling process and
shipped once to every worker: the process pool's initializer, or ``client.scatter(...,
broadcast=True)`` on Dask), calls :func:`brdfdiff.engine.compare`, evaluates every rule of its
pair and returns a :class:`PairOutcome` holding plain data only (images only for failing
surfaces, and only when the HTML report or the maps were asked for).  Called without shared
data it reads the files itself (per-process table cache).
"""

from __future__ import annotations

import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfdiff import engine  # module attribute: engine.compare is patched in tests
from brdfdiff.brdf import load_brdf as load_brdf_arg
from brdfdiff.display import DisplaySettings, quantize_uint8
from brdfdiff.errors import BrdfdiffError, InvalidInput
from brdfdiff.gate.baseline import baseline_entry, load_baseline, read_raw_pairs, write_baseline
from brdfdiff.gate.checks import (
    Check,
    evaluate_baseline,
    evaluate_metrics,
    evaluate_missing,
    evaluate_pixels,
    status_of,
)
from brdfdiff.gate.config import BaselineSettings, GateConfig
from brdfdiff.gate.pairing import PairSpec
from brdfdiff.infra.executors import SerialExecutor
from brdfdiff.maps import MAP_NAMES
from brdfdiff.metrics import DEFAULT_METRICS, MetricContext, difference_maps
from brdfdiff.metrics.directions import base_metric
from brdfdiff.notebook.gate import gate_html
from brdfdiff.reprs import ShortRepr, block, clip, num
from brdfdiff.table_store import TableStore

__all__ = ["PairTask", "SurfaceOutcome", "PairOutcome", "GateReport", "GateInputError",
           "GateShared", "run_pair", "run_gate"]


class GateInputError(InvalidInput):
    """Bad input found while running (unreadable BRDF file, ...): exit code 2."""


@dataclass(frozen=True)
class PairTask:
    """Everything a worker needs for one pair (picklable)."""

    index: int
    pair: PairSpec
    metrics: tuple
    maps: tuple
    baseline: dict | None  # this pair's stored entry, or None
    baseline_settings: BaselineSettings | None  # None: no baseline comparison
    want_images: bool
    want_all_maps: bool
    tables_dir: str | None


@dataclass
class SurfaceOutcome:
    """The verdict on one surface of one pair.

    Attributes
    ----------
    surface : str
    status : {"pass", "warn", "fail"}
    metrics : dict of str -> float
    checks : list of Check
    pixel : dict
        Per-pixel statistics (:func:`~brdfdiff.gate.checks.evaluate_pixels`), empty without pixel
        rules.
    images : dict
        Only for failing surfaces when images were requested: ``reference_display``,
        ``test_display`` (uint8 (H, W, 3)), ``reference_linear``, ``test_linear`` (float32) and
        ``maps`` (name -> float32 (H, W)), and ``blind_spot`` (the surface's
        :class:`~brdfdiff.blindspot.BlindSpotReport`, or None when it was not computed).
    """

    surface: str
    status: str
    metrics: dict
    checks: list
    pixel: dict = field(default_factory=dict)
    images: dict = field(default_factory=dict, repr=False)  # arrays: not in repr()

    @property
    def failures(self) -> list:
        """Checks that failed (severity fail)."""
        return [c for c in self.checks if not c.passed and c.severity == "fail"]

    @property
    def warnings(self) -> list:
        """Checks that did not pass with severity warn."""
        return [c for c in self.checks if not c.passed and c.severity == "warn"]


@dataclass
class PairOutcome:
    """The result of :func:`run_pair`: the compare JSON plus one :class:`SurfaceOutcome` per
    surface, or an input error."""

    index: int
    pair: PairSpec
    surfaces: list = field(default_factory=list)
    result: dict | None = field(default=None, repr=False)  # the full compare JSON
    seconds: float = 0.0
    error: str | None = None

    @property
    def status(self) -> str:
        """Worst surface status."""
        st = [s.status for s in self.surfaces]
        return "fail" if "fail" in st else "warn" if "warn" in st else "pass"


def _pair_line(p) -> str:
    """One pair of a gate report in one line: verdict, name, and what failed or warned first
    (else the first surface's headline figures)."""
    if p.error:
        return f"ERROR {p.pair.name}: {p.error}"
    mark = {"pass": "pass ", "warn": "warn ", "fail": "FAIL "}[p.status]
    bad = [(s.surface, c) for s in p.surfaces for c in (s.failures or s.warnings)]
    if bad:
        surface, c = bad[0]
        more = f" (+{len(bad) - 1} more)" if len(bad) > 1 else ""
        return f"{mark} {p.pair.name}  {surface}: {c.message}{more}"
    figures = "  ".join(f"{s.surface} " + "  ".join(
        f"{k} {num(s.metrics[k])}" for k in ("delta_e2000", "ssim") if k in s.metrics)
        for s in p.surfaces[:2])
    return f"{mark} {p.pair.name}  {figures}"


@dataclass(repr=False)
class GateReport(ShortRepr):
    """A whole gate run.

    Attributes
    ----------
    config : GateConfig
    pairs : list of PairOutcome
        In pair order.
    seconds : float
        Wall time.
    workers : int
    no_fail : bool
        ``--no-fail``: report failures but exit 0.
    baseline_written : pathlib.Path or None
    """

    config: GateConfig
    pairs: list
    seconds: float
    workers: int = 1
    no_fail: bool = False
    baseline_written: Path | None = None

    def cases(self):
        """``(pair outcome, surface outcome)`` in report order (pair order, then surface)."""
        for p in self.pairs:
            for s in p.surfaces:
                yield p, s

    def counts(self) -> dict:
        """Number of pair-surface cases per status, and in total."""
        c = {"pass": 0, "warn": 0, "fail": 0}
        for _, s in self.cases():
            c[s.status] += 1
        c["total"] = sum(c.values())
        return c

    @property
    def status(self) -> str:
        """``"fail"`` if any case failed, ``"warn"`` if any warned, else ``"pass"``."""
        c = self.counts()
        return "fail" if c["fail"] else "warn" if c["warn"] else "pass"

    @property
    def exit_code(self) -> int:
        """0 pass (warnings allowed) or ``--no-fail``; 1 a threshold or baseline failed."""
        return 1 if self.status == "fail" and not self.no_fail else 0

    def __repr__(self) -> str:
        """The short form (at most 10 lines): status, exit code, pairs passed / warned /
        failed, then one line per pair, failing pairs first.

        The full report is :func:`brdfdiff.gate.reports.report_json` and the HTML display.
        """
        by = {"pass": 0, "warn": 0, "fail": 0}
        errors = 0
        for p in self.pairs:
            if p.error:
                errors += 1
            else:
                by[p.status] += 1
        c = self.counts()
        head = (f"GateReport {self.status.upper()}, exit code {self.exit_code}: "
                f"{len(self.pairs)} pair(s): {by['pass']} passed, {by['warn']} warned, "
                f"{by['fail']} failed" + (f", {errors} error(s)" if errors else "") +
                f"; {c['total']} case(s) in {self.seconds:.1f} s")
        order = {"fail": 0, "warn": 1, "pass": 2}
        pairs = sorted(self.pairs, key=lambda p: -1 if p.error else order[p.status])
        rows = [_pair_line(p) for p in pairs]
        if self.no_fail and c["fail"]:
            rows.insert(0, "--no-fail: failures reported, exit code 0")
        if self.baseline_written:
            rows.insert(0, clip(f"baseline written to {self.baseline_written}"))
        return block(head, rows, "more pairs")

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.notebook.gate.gate_html`)."""
        return gate_html(self)


@dataclass
class GateShared:
    """What every pair of a run reads, loaded once in the calling process.

    Attributes
    ----------
    token : str
        Identifies this run's data (a worker keeps one table store per token).
    tables_dir : str or None
    tables : dict
        ``(recipe name, width, height) -> LoadedTable`` for every surface and size of the run.
    brdfs : dict
        BRDF argument (path or spec text) -> loaded BRDF.
    store : TableStore or None
        A caller's own store, for a pair run in the calling process
        (:func:`brdfdiff.testing.assert_brdf_close`): its tables and their shading are used
        as they are, not copied into a per-run store.  Never sent to a worker process.
    """

    token: str
    tables_dir: str | None
    tables: dict
    brdfs: dict
    store: object = None


# ------------------------------------------------------------------------------------- worker
_STORES: dict = {}
_SHARED_STORES: dict = {}


def _shared_store(shared: GateShared):
    """A per-process :class:`~brdfdiff.table_store.TableStore` serving the shipped tables."""
    store = _SHARED_STORES.get(shared.token)
    if store is None:
        class _ShippedStore(TableStore):
            def _load_or_build(self, name, w, h, stop=None):
                table = shared.tables.get((name, w, h))
                if table is None:  # not shipped (cannot happen for the run's pairs)
                    return super()._load_or_build(name, w, h, stop=stop)
                return table

        _SHARED_STORES.clear()  # one run at a time per worker: drop older runs' tables
        store = _SHARED_STORES[shared.token] = _ShippedStore(directory=shared.tables_dir,
                                                             build_missing=True)
    return store


def _store(directory: str | None):
    key = directory or ""
    if key not in _STORES:
        _STORES[key] = TableStore(directory=directory, build_missing=True)
    return _STORES[key]


def _first_line(exc: BaseException) -> str:
    msg = str(exc) or exc.__class__.__name__
    if isinstance(exc, OSError) and exc.filename:
        msg = f"{exc.filename}: {exc.strerror}"
    if isinstance(exc, LookupError) and msg.startswith(("'", '"')):
        msg = msg[1:-1]
    return msg.splitlines()[0]


def run_pair(task: PairTask, shared: GateShared | None = None,
             raise_errors: bool = False) -> PairOutcome:
    """Compare one pair and evaluate its rules (the worker function of the executor).

    Parameters
    ----------
    task : PairTask
    shared : GateShared, optional
        The run's loaded BRDFs and tables; without it, read from the files.
    raise_errors : bool
        Let an input error (a :class:`~brdfdiff.errors.BrdfdiffError` or ``OSError``) through
        as it was raised, instead of recording it in the outcome (one pair on its own:
        :func:`brdfdiff.testing.assert_brdf_close`).

    Returns
    -------
    PairOutcome
        With ``error`` set (and no surfaces) when an input could not be read.
    """
    t0 = time.perf_counter()
    pair = task.pair
    try:
        if shared is not None:
            ref, test = shared.brdfs[pair.reference], shared.brdfs[pair.test]
            store = shared.store if shared.store is not None else _shared_store(shared)
        else:
            ref = load_brdf_arg(pair.reference, "REF")
            test = load_brdf_arg(pair.test, "TEST")
            store = _store(task.tables_dir)
        result = engine.compare(ref, test, surfaces=list(pair.surfaces), metrics=list(task.metrics),
                         maps=list(task.maps), resolution=pair.resolution, region=pair.region,
                         store=store, implementation=pair.implementation,
                         blind_spot_domain=pair.blind_spot_domain)
    except (BrdfdiffError, OSError) as exc:
        if raise_errors:
            raise
        return PairOutcome(task.index, pair, error=f"pair {pair.name!r}: {_first_line(exc)}",
                           seconds=time.perf_counter() - t0)
    surfaces = []
    for name, s in result.surfaces.items():
        skipped = result.reproducibility["metrics"][name].get("skipped", {})
        values = {**s.metrics, **_blind_spot_values(s.blind_spot)}
        checks: list[Check] = evaluate_metrics(
            values, pair.rules.with_default_blind_spot_warning(), skipped)
        pixel: dict = {}
        lit = store.shading(name, pair.resolution).lit_mask
        if pair.rules.has_pixel_rules:
            counted = lit  # without a measurement: in no pixel rule (MISSING_DATA_RULE)
            if s.missing_mask is not None and s.missing_mask.shape == lit.shape:
                counted = lit & ~s.missing_mask
            pchecks, pixel = evaluate_pixels(s.maps["delta_e2000"], counted, pair.rules)
            checks.extend(pchecks)
        checks.extend(evaluate_missing(
            s.missing_pixels,
            result.reproducibility["metrics"][name].get("missing_data")))
        if task.baseline_settings is not None:
            checks.extend(_baseline_checks(task, name, s.metrics))
        status = status_of(checks)
        images = {}
        if task.want_images and status == "fail":
            images = _images(s, lit, pair, task.want_all_maps)
        surfaces.append(SurfaceOutcome(name, status, values, checks, pixel, images))
    return PairOutcome(task.index, pair, surfaces, result.to_json(),
                       seconds=time.perf_counter() - t0)


def _blind_spot_values(report) -> dict:
    """The rule values of a blind-spot report (visible_fraction 1 when the BRDFs do not
    differ: nothing is hidden)."""
    if report is None:
        return {}
    out = {"domain_error": report.domain_error}
    out["visible_fraction"] = 1.0 if report.visible_fraction is None else \
        report.visible_fraction
    if report.seen_error is not None:
        out["seen_error"] = report.seen_error
    return out


def _baseline_checks(task: PairTask, surface: str, values: dict) -> list:
    bs = task.baseline_settings
    entry = task.baseline
    pair = task.pair
    if entry is not None:
        same = (entry.get("resolution") == (tuple(pair.resolution) if pair.resolution else None)
                and entry.get("region", "image") == pair.region)
        if not same:
            res = entry.get("resolution")
            rec = f"{res[0]}x{res[1]}" if res else "recipe size"
            return [Check("baseline_settings", "*", float("nan"), float("nan"), "fail", False,
                          f"baseline recorded at {rec}, region {entry.get('region')}; this run "
                          "differs (update the baseline)")]
    stored = entry["surfaces"].get(surface) if entry is not None else None
    return evaluate_baseline(values, stored, bs.tolerance, bs.epsilon, bs.metrics)


def _images(s, lit, pair: PairSpec, all_maps: bool) -> dict:
    maps = dict(s.maps)
    missing = [m for m in (MAP_NAMES if all_maps else ("delta_e2000",)) if m not in maps]
    if missing:
        ctx = MetricContext(s.reference_linear, s.test_linear, lit, pair.region,
                            DisplaySettings())
        maps.update(difference_maps(ctx, missing))

    def u8(img):
        return quantize_uint8(np.asarray(img, np.float32))

    return {
        "reference_display": u8(s.reference_display),
        "test_display": u8(s.test_display),
        "reference_linear": np.asarray(s.reference_linear, np.float32),
        "test_linear": np.asarray(s.test_linear, np.float32),
        "maps": {k: np.asarray(v, np.float32) for k, v in maps.items()},
        "blind_spot": s.blind_spot,
    }


# ------------------------------------------------------------------------------------- runner
def _check_inputs(pairs) -> None:
    """Fail fast (exit 2) on missing input files before any work is dispatched."""
    for p in pairs:
        for label, src in (("REF", p.reference), ("TEST", p.test)):
            if src.lstrip().startswith("{"):
                continue
            path = Path(src[1:] if src.startswith("@") else src)
            if not path.exists():
                raise GateInputError(f"pair {p.name!r}: {label}: {path}: no such file")
            if path.is_dir():
                raise GateInputError(f"pair {p.name!r}: {label}: {path}: is a directory")


def _prebuild_tables(pairs, tables_dir, log=None) -> dict:
    """Build missing tables once in this process, so workers never race to build them; return
    every table of the run, ``(recipe name, width, height) -> LoadedTable``."""
    store = _store(tables_dir)
    tables = {}
    for p in pairs:
        for s in p.surfaces:
            key = store._key(s, p.resolution)
            if key in tables:
                continue
            if not store.path(s, p.resolution).is_file() and log:
                w, h = p.resolution or store.default_size(s)
                log(f"building table {s} {w}x{h} -> {store.path(s, p.resolution)}")
            tables[key] = store.get(s, p.resolution)
    return tables


def _load_brdfs(pairs) -> dict:
    """Every BRDF of the run, read once: argument text -> BRDF (bad input: GateInputError)."""
    out: dict = {}
    for p in pairs:
        for label, src in (("REF", p.reference), ("TEST", p.test)):
            if src in out:
                continue
            try:
                out[src] = load_brdf_arg(src, label)
            except (BrdfdiffError, OSError) as exc:
                raise GateInputError(f"pair {p.name!r}: {_first_line(exc)}") from None
    return out


def run_gate(config: GateConfig, executor=None, *, no_fail: bool = False,
             want_images: bool = False, want_all_maps: bool = False,
             tables_dir: str | None = None, on_done=None, log=None) -> GateReport:
    """Run every pair of ``config`` and evaluate thresholds, pixel rules and the baseline.

    Parameters
    ----------
    config : GateConfig
    executor : Executor, optional
        :mod:`brdfdiff.infra.executors` executor (serial, local processes, Dask); default
        :class:`~brdfdiff.infra.executors.SerialExecutor`.
    no_fail : bool
        Report failures but give exit code 0.
    want_images : bool
        Return renders and the ΔE2000 map of failing surfaces (HTML report, maps).
    want_all_maps : bool
        Also every other difference map of failing surfaces (``--maps``).
    tables_dir : str, optional
        Direction-table directory (default ``$BRDFDIFF_TABLES`` or the repository's tables/).
    on_done : callable, optional
        Called once per finished pair (progress bar).
    log : callable, optional
        Receives progress lines (table builds).

    Returns
    -------
    GateReport

    Raises
    ------
    ValueError
        Bad input (:class:`GateInputError`): missing or invalid BRDF file, bad baseline file.
    """
    t0 = time.perf_counter()
    executor = executor or SerialExecutor()
    pairs = list(config.pairs)
    if not pairs:
        raise GateInputError(f"{config.source}: no pairs to check")
    bs = config.baseline
    if bs.update and bs.file is None:
        raise GateInputError("--update-baseline needs --baseline FILE")
    _check_inputs(pairs)
    stored: dict = {}
    compare_baseline = bs.file is not None and not bs.update
    if compare_baseline:
        stored = load_baseline(bs.file)
    elif bs.update:
        read_raw_pairs(bs.file)  # a corrupt existing file is an input error, not overwritten
    tables = _prebuild_tables(pairs, tables_dir, log)
    shared = GateShared(uuid.uuid4().hex, tables_dir, tables, _load_brdfs(pairs))
    if log:
        log(f"checking {len(pairs)} pair(s) with {getattr(executor, 'workers', 1)} worker(s)")
    tasks = []
    for i, p in enumerate(pairs):
        metrics = list(p.metrics or DEFAULT_METRICS)
        metrics += [m for m in p.rules.metrics_needed() if m not in metrics]
        if compare_baseline and bs.metrics:
            metrics += [b for b in map(base_metric, bs.metrics) if b not in metrics]
        maps = ("delta_e2000",) if p.rules.has_pixel_rules else ()
        tasks.append(PairTask(i, p, tuple(metrics), maps, stored.get(p.name),
                              bs if compare_baseline else None, want_images, want_all_maps,
                              tables_dir))
    outcomes = executor.map(run_pair, tasks, on_done, shared=shared)
    for o in outcomes:
        if o.error:
            raise GateInputError(o.error)
    report = GateReport(config, list(outcomes), time.perf_counter() - t0,
                        workers=getattr(executor, "workers", 1), no_fail=no_fail)
    if bs.update:
        entries = {o.pair.name: baseline_entry(o.pair, {s.surface: s.metrics for s in o.surfaces})
                   for o in outcomes}
        report.baseline_written = write_baseline(bs.file, entries, read_raw_pairs(bs.file))
    return report
