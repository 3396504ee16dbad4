"""Running the experiment: one task per (material, filter, level), in this process or in worker
processes behind :mod:`brdfdiff.infra.executors`'s executor seam.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from brdfdiff import engine  # module attribute: engine.compare is patched in tests
from brdfdiff.brdf import apply_filter
from brdfdiff.errors import InvalidInput
from brdfdiff.infra.executors import ProcessExecutor, SerialExecutor
from brdfdiff.metrics.context import REGIONS
from brdfdiff.precompute.recipes import SHIPPED
from brdfdiff.table_store import TableStore, default_store
from brdfdiff.validation import check_choice

from .definitions import (
    ISOTROPIC_DOMAIN,
    MATERIALS,
    VISIBLE_FRACTION,
    Task,
    _utia_brdf,
    available_metrics,
    make_tasks,
    tabulate_material,
)

_TABLE_CACHE: dict[str, np.ndarray] = {}  # tabulated references, per process
_WORKER_STORES: dict[str, object] = {}  # a worker's read-only table store, per directory


@dataclass(frozen=True)
class _RunSpec:
    """What every task of one run shares (sent once to each worker process)."""

    tables_dir: str
    surfaces: tuple[str, ...]
    metrics: tuple[str, ...]
    resolution: tuple[int, int] | None
    region: str
    store: object = None  # the caller's store, in-process runs only (not sent to workers)


def _run_shared(task: Task, spec: _RunSpec) -> list[tuple]:
    """:func:`run_task` with the run's shared settings (the executor's task function)."""
    store = spec.store
    if store is None:
        store = _WORKER_STORES.get(spec.tables_dir)
        if store is None:
            store = _WORKER_STORES[spec.tables_dir] = TableStore(spec.tables_dir,
                                                                 build_missing=False)
    return run_task(task, spec.surfaces, spec.metrics, spec.resolution, store, spec.region)


def run_task(task: Task, surfaces, metrics, resolution, store=None,
             region: str = "image") -> list[tuple]:
    """Compare the reference and the degraded version of one task on every surface.

    Parameters
    ----------
    task : Task
    surfaces, metrics : list of str
    resolution : (W, H) or None
    store : brdfdiff.table_store.TableStore, optional
        Default: :func:`brdfdiff.table_store.default_store` (the user cache).
    region : {"image", "lit"}
        Metrics over the whole image (as the paper) or over the lit pixels only.

    Returns
    -------
    list of tuple
        ``(material, kind, filter, level, surface, metric_key, value)`` rows; ``metric_key``
        includes the extra statistics (e.g. ``delta_e2000_p95``).
    """
    store = store if store is not None else default_store()

    ref_values = _TABLE_CACHE.get(task.material)
    if ref_values is None:
        ref_values = _TABLE_CACHE[task.material] = tabulate_material(task.material)
    test_values = apply_filter(ref_values, task.filter, task.level)
    ref = _utia_brdf(ref_values, f"{task.material}.bin")
    test = _utia_brdf(test_values, f"{task.material}_{task.filter}{task.level:g}.bin")
    result = engine.compare(ref, test, surfaces=list(surfaces), metrics=list(metrics),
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
    store : brdfdiff.table_store.TableStore, optional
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
    t_start = time.perf_counter()
    log = log or (lambda line: None)
    store = store or TableStore()
    surfaces = list(surfaces or SHIPPED)
    for s in surfaces:
        store.recipe(s)  # LookupError on unknown names
    tasks = make_tasks(materials, filters, n_levels)
    if workers < 1:
        raise InvalidInput(f"--workers must be >= 1, got {workers}")
    region = check_choice("region", region, REGIONS)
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
    done = 0

    def _progress():
        nonlocal done
        done += 1
        log(f"[{done}/{len(tasks)}] tasks done ({time.perf_counter() - t_start:.0f} s)")

    spec = _RunSpec(str(store.directory), tuple(surfaces), tuple(metrics), size, region,
                    store=store if workers == 1 else None)
    # one numba thread per worker: the tasks are the parallelism
    executor = (SerialExecutor() if workers == 1 else
                ProcessExecutor(workers, preload=("brdfdiff.experiments.sensitivity",),
                                threads_per_worker=1))
    with executor:
        per_task = executor.map(_run_shared, tasks, on_done=_progress, shared=spec)
    rows = [row for task_rows in per_task for row in task_rows]
    return {"rows": rows, "metrics": metrics, "skipped": skipped, "surfaces": surfaces,
            "materials": list(dict.fromkeys(t.material for t in tasks)),
            "filters": list(dict.fromkeys(t.filter for t in tasks)),
            "tasks": len(tasks), "resolution": res, "workers": workers, "region": region,
            "seconds": time.perf_counter() - t_start}
