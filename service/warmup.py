"""Warm-up: build the tables and compile the kernels before the first comparison.

brdfdiff's kernels are numba functions compiled on first call and cached on disk
(:func:`brdfdiff.infra.userdirs.numba_cache_dir`).  On a fresh install the first
comparison therefore pays for compilation (tens of seconds on two cores), and the first use of
each table pays for its build.  :func:`warm` does both ahead of time:

1. *tables*: every shipped table and stack at the requested size, read or built;
2. *kernels*: one small comparison (on a synthetic 240x180 table of random directions, no
   rendering; MS-SSIM needs 176 pixels a side) per analytic model and per measured format,
   with every metric and map of the registry, so that every kernel on the comparison path is
   compiled (or loaded from numba's cache).  On a cold cache this runs in a second process
   while the first builds the tables (numba compiles on one core), then the first loads the
   compiled kernels.

``brdfdiff warmup`` runs it for container and CI images; ``brdfdiff serve`` runs it in the
background and answers ``503 {"status": "starting"}`` on ``/v1/health`` until it is done.
"""

from __future__ import annotations

import logging
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from brdfdiff import engine  # module attribute: engine.compare is patched in tests
from brdfdiff.brdf import MODELS, parse_material
from brdfdiff.brdf.loader import load_brdf
from brdfdiff.brdf.measured.grid import write_grid
from brdfdiff.brdf.measured.merl import write_merl
from brdfdiff.brdf.measured.rgl import tabulate_microfacet_rgl
from brdfdiff.brdf.measured.utia import write_utia
from brdfdiff.display import quantize_uint8
from brdfdiff.errors import BuildStopped, raise_if_stopped
from brdfdiff.infra.kernels import kernels_ready, mark_warm
from brdfdiff.maps import MAP_NAMES, heatmap_rgb
from brdfdiff.metrics import METRICS
from brdfdiff.precompute.coverage import N_ISO_CELLS, lit_iso_histogram, onion_histogram
from brdfdiff.reference_cache import ReferenceCache
from brdfdiff.table_store import TableStore, default_store
from brdfdiff.tables.schema import LoadedTable, content_digest

__all__ = ["WarmupState", "warm", "warm_kernels", "synthetic_table", "start_kernel_warmup",
           "stop_helper"]

_log = logging.getLogger("brdfdiff.kernels")


#: Size of the throw-away table the kernels are compiled on (pixels).
KERNEL_TABLE_SIZE = (240, 180)


@dataclass
class WarmupState:
    """Progress of a warm-up, safe to read from other threads (``as_dict``).

    Attributes
    ----------
    phase : str
        ``"pending"``, ``"tables"``, ``"kernels"``, ``"ready"``, ``"failed"`` or
        ``"stopped"`` (the service is shutting down).
    done, total : int
        Steps finished and steps in all (tables, then kernel groups).
    current : str
        What is being done now.
    error : str or None
        Why the warm-up failed (the service still serves; kernels then compile on demand).
    background : str
        What ``brdfdiff serve`` does after ready: ``"none"`` (nothing to do), ``"building"``
        (the other recipes and the view stacks are being built or loaded; they compete with
        requests for the cores), ``"done"`` or ``"failed"``.
    background_left : int
        Tables of the background step not yet built or loaded.
    """

    phase: str = "pending"
    done: int = 0
    total: int = 0
    current: str = ""
    error: str | None = None
    background: str = "none"
    background_left: int = 0
    started: float = field(default_factory=time.monotonic)
    finished: float | None = None
    helper: object = field(default=None, repr=False)  # the kernel-compiling process, if any
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def update(self, **kw) -> None:
        with self._lock:
            for k, v in kw.items():
                setattr(self, k, v)

    @property
    def ended(self) -> bool:
        """True once the warm-up has ended, done (phase ``"ready"``) or not (``"failed"``):
        the service serves requests from then on (kernels compile on demand after a
        failure)."""
        return self.phase in ("ready", "failed")

    def as_dict(self) -> dict:
        with self._lock:
            end = self.finished if self.finished is not None else time.monotonic()
            return {"phase": self.phase, "done": self.done, "total": self.total,
                    "current": self.current, "elapsed_s": round(end - self.started, 2),
                    "error": self.error, "background": self.background,
                    "background_left": self.background_left}


def _kernel_pairs(tmp: Path):
    """(label, reference, test) pairs that together reach every BRDF kernel, the most used
    first (GGX, the README's pair; then the other models; then the measured formats, whose
    small files are written by our own writers only when their turn comes)."""
    ggx = parse_material({"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.3}})
    yield "model ggx", ggx, parse_material({"model": "ggx", "params": {"alpha_x": 0.3}})
    for name in MODELS:
        if name != "ggx":
            yield f"model {name}", ggx, parse_material({"model": name, "params": {}})
    writers = {
        "merl": ("w.binary", lambda p: write_merl(p, ggx)),
        "utia": ("w.bin", lambda p: write_utia(p, ggx)),
        "rgl": ("w.bsdf", lambda p: tabulate_microfacet_rgl(p, ggx, 0.2, 0.3, n_theta_i=4,
                                                             res=8, ndf_res=16)),
        "grid": ("w.h5", lambda p: write_grid(p, ggx)),
    }
    for fmt, (fname, write) in writers.items():
        path = tmp / fname
        write(path)
        yield f"format {fmt}", ggx, load_brdf(str(path))


def synthetic_table(size=KERNEL_TABLE_SIZE, seed: int = 0):
    """A direction table made of random directions (no rendering), for compiling kernels.

    Every pixel but a 4-pixel frame is lit, with directions drawn uniformly over the upper
    hemisphere; the frame is background.  Its arrays have exactly the dtypes and layout of a
    table read from disk, so the kernels compiled on it are the ones a real table uses.

    Returns
    -------
    LoadedTable
    """
    import numpy as np

    w, h = size
    rng = np.random.default_rng(seed)
    data = {k: rng.uniform(0, np.pi / 2 * 0.98, (h, w)).astype(np.float32)
            for k in ("theta_i", "theta_v")}
    data |= {k: rng.uniform(0, 2 * np.pi, (h, w)).astype(np.float32) for k in ("phi_i", "phi_v")}
    mask = np.zeros((h, w), np.uint8)
    mask[4:-4, 4:-4] = 1
    data["mask"] = mask
    data["light_distance"] = np.ones((h, w), np.float32)
    lit = mask == 1
    hist = onion_histogram(*(data[k][lit].astype(np.float64)
                             for k in ("theta_i", "phi_i", "theta_v", "phi_v")))
    data["onion_histogram"] = hist.astype(np.uint32)
    iso = lit_iso_histogram(data["theta_i"], data["phi_i"], data["theta_v"], data["phi_v"], mask)
    data["iso_histogram"] = iso.astype(np.uint32)
    attrs = {"name": "synthetic", "width": w, "height": h,
             "coverage_4d": float(np.count_nonzero(hist)) / hist.size,
             "coverage_iso": float(np.count_nonzero(iso)) / N_ISO_CELLS,
             "dark_fraction": 0.0, "surface": "synthetic", "surface_params": {}}
    return LoadedTable(path=Path("synthetic"), data=data, attrs=attrs,
                       digest=content_digest({k: data[k] for k in
                                              ("theta_i", "phi_i", "theta_v", "phi_v",
                                               "mask")}))


def warm_kernels(log=None, on_step=None, stop=None) -> int:
    """Compile (or load from numba's cache) every kernel of the comparison path.

    The comparisons run on :func:`synthetic_table` (no rendering), so this does not compile
    the renderer and can run beside a table build (:func:`warm` runs it in a second process).

    Parameters
    ----------
    log : callable, optional
        Receives one line per step.
    on_step : callable, optional
        ``on_step(label)`` before each step (progress).
    stop : threading.Event, optional
        Checked before each step; once set,
        :class:`~brdfdiff.errors.BuildStopped` is raised (the steps already run
        stay in numba's cache, which numba writes atomically).

    Returns
    -------
    int
        Number of comparisons run.
    """
    metrics = [m for m in METRICS if m != "vdp"]  # vdp: optional package, compiled by torch
    with tempfile.TemporaryDirectory(prefix="brdfdiff-warmup-") as d:
        tmp = Path(d)
        store = TableStore(tmp, build_missing=False)
        store.add("synthetic", synthetic_table())
        n = 0
        for label, ref, test in _kernel_pairs(tmp):
            raise_if_stopped(stop, "warm-up stopped")
            n += 1
            if on_step:
                on_step(label)
            t0 = time.perf_counter()
            result = engine.compare(ref, test, surfaces=["synthetic"], metrics=metrics,
                             maps=list(MAP_NAMES), resolution=KERNEL_TABLE_SIZE, store=store,
                             reference_cache=ReferenceCache(0))
            if log:
                log(f"warmup: {label} in {time.perf_counter() - t0:.2f} s")
        if on_step:
            on_step("image encoders")
        _warm_encoders(result.surfaces["synthetic"])
    mark_warm()
    return n


def start_kernel_warmup():
    """Compile the kernels in a second process (``brdfdiff warmup --kernels-only``), into the
    same numba cache, while this process does other work (builds tables).

    Numba compiles on one core; this uses the other.  Returns the :class:`subprocess.Popen`
    (terminate it when no longer needed; the cache is written atomically), or None when it
    cannot start.
    """
    import os
    import subprocess
    import sys

    import numba

    # the helper compiles into this process's kernel cache (brdfdiff.infra.kernel_cache:
    # the user's NUMBA_CACHE_DIR when this process has one, else brdfdiff's directory)
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(numba.config.CACHE_DIR or "")
    try:
        return subprocess.Popen([sys.executable, "-m", "brdfdiff", "warmup", "--kernels-only"],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=env)
    except OSError:
        return None


def stop_helper(helper, timeout: float = 2.0) -> None:
    """Terminate the process of :func:`start_kernel_warmup` (if it still runs) and reap it."""
    if helper is None or helper.poll() is not None:
        return
    helper.terminate()
    try:
        helper.wait(timeout)
    except Exception:  # noqa: BLE001 - it ignored SIGTERM: kill it
        helper.kill()
        helper.wait()


def _warm_encoders(surface) -> None:
    """The kernels that turn a result into images (8-bit display, heat maps), for both the
    read-only arrays of the reference cache and the writable ones of a test."""
    import numpy as np

    for img in (surface.reference_display, surface.test_display):
        quantize_uint8(img)
        ro = img.view()
        ro.flags.writeable = False
        quantize_uint8(ro)
    for m in surface.maps.values():
        heatmap_rgb(np.asarray(m))


def kernel_steps() -> int:
    """Number of kernel steps :func:`warm_kernels` reports (for progress totals)."""
    return 1 + len(MODELS) + 4


def warm(store=None, surfaces=None, resolution=None, log=None,
         state: WarmupState | None = None, kernels: bool = True, stop=None) -> dict:
    """Build the tables and compile the kernels.

    Parameters
    ----------
    store : TableStore, optional
        Where tables are read or built (default: the engine's default store).
    surfaces : list of str, optional
        Tables and stacks to prepare (default: every one the store knows).
    resolution : (int, int), optional
        Their size (default: each recipe's).
    log : callable, optional
        Receives progress lines.
    state : WarmupState, optional
        Updated as the warm-up goes (the service's ``/v1/health`` reads it).
    kernels : bool
        Also compile the kernels (step 2).
    stop : threading.Event, optional
        Checked between tables, while the second process compiles (every 0.1 s) and between
        kernel steps: once set, the second process is terminated and ``BuildStopped`` is
        raised (a table being built is finished and written whole, or not written at all).

    Returns
    -------
    dict
        ``{"tables": [names], "comparisons": n, "tables_s", "kernels_s", "total_s"}``.
    """
    store = store or default_store()
    state = state or WarmupState()
    names = list(surfaces or store.names())
    helper = (start_kernel_warmup() if kernels and not (kernels_ready("compare")
                                                          and kernels_ready("tables"))
              else None)
    total = len(names) + (kernel_steps() if kernels else 0)
    state.update(phase="tables", total=total, done=0, started=time.monotonic(), helper=helper)
    t0 = time.perf_counter()
    try:
        for name in names:
            raise_if_stopped(stop, "warm-up stopped")
            state.update(current=f"table {name}")
            t = time.perf_counter()
            store.get(name, resolution, stop=stop)
            if log:
                log(f"warmup: table {name} ready in {time.perf_counter() - t:.2f} s")
            state.update(done=state.done + 1)
        t1 = time.perf_counter()
        n = 0
        if kernels:
            state.update(phase="kernels", current="compiling in a second process")
            if helper is not None:  # it compiles into the cache: loading below is quick
                if stop is None:
                    helper.wait()
                while stop is not None and helper.poll() is None and not stop.wait(0.1):
                    pass
            raise_if_stopped(stop, "warm-up stopped")

            def step(label):
                state.update(current=label, done=min(state.done + 1, total))

            n = warm_kernels(log=log, on_step=step, stop=stop)
        t2 = time.perf_counter()
    except BaseException as exc:  # also KeyboardInterrupt and BuildStopped: no orphaned helper
        stop_helper(helper)
        if isinstance(exc, BuildStopped):
            state.update(phase="stopped", error=None, finished=time.monotonic())
        else:
            state.update(phase="failed", error=f"{type(exc).__name__}: {exc}",
                         finished=time.monotonic())
        raise
    state.update(phase="ready", done=total, current="", finished=time.monotonic())
    return {"tables": names, "comparisons": n, "tables_s": round(t1 - t0, 3),
            "kernels_s": round(t2 - t1, 3), "total_s": round(t2 - t0, 3)}
