"""Runtime pieces of the HTTP service: the bounded work pool and the result store."""

from __future__ import annotations

import asyncio
import functools
import math
import secrets
import threading
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Saturated", "WorkPool", "StoredSurface", "StoredResult", "ResultStore"]


class Saturated(Exception):
    """Every worker is busy and the wait queue is full; ``retry_after`` in seconds."""

    def __init__(self, retry_after: int):
        super().__init__(f"server busy, retry after {retry_after} s")
        self.retry_after = retry_after


def _cores() -> int:
    import os

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, cores or 1)


def _share_cores(workers: int, cores: int) -> None:
    """Give each worker thread its share of the cores for numba's parallel kernels.

    Without this, ``workers`` concurrent jobs each start a team of all-core OpenMP threads and
    the oversubscribed teams spin against each other (measured: a 2-thread compare takes twice
    its single-thread time when another runs beside it).  ``numba.set_num_threads`` is
    per calling thread.  This is the floor; :meth:`WorkPool._job` raises it for a job that
    runs alone.
    """
    import numba

    numba.set_num_threads(max(1, min(numba.config.NUMBA_NUM_THREADS, cores // workers)))


class WorkPool:
    """CPU work off the event loop: ``workers`` threads and at most ``max_queue`` waiting jobs.

    Parameters
    ----------
    workers : int
        Worker threads.
    max_queue : int
        Jobs that may wait for a thread; one more raises :class:`Saturated` instead of queueing.
    cores : int, optional
        Cores this pool may use for numba's parallel kernels (default: the CPUs of this
        process; ``brdfdiff serve --processes N`` passes cores / N).  A job that starts while
        ``k`` jobs run gets ``cores // k`` numba threads (at least 1): a lone request uses
        every core, a full pool one core per job, so one client's latency is the in-process
        engine's and the throughput under load is unchanged.

    Notes
    -----
    The admission counter is only touched from the event loop thread, so it needs no lock.
    """

    def __init__(self, workers: int, max_queue: int, cores: int | None = None):
        self.workers = workers
        self.capacity = workers + max_queue
        self.pending = 0
        self.cores = max(1, int(cores or _cores()))
        self._running = 0
        self._running_lock = threading.Lock()
        self._mean_s = 0.2
        self._executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="brdfdiff",
                                            initializer=_share_cores,
                                            initargs=(workers, self.cores))

    def _job(self, fn, args, kwargs):
        import numba

        with self._running_lock:
            self._running += 1
            running = self._running
        try:
            numba.set_num_threads(max(1, min(numba.config.NUMBA_NUM_THREADS,
                                             self.cores // running)))
            return fn(*args, **kwargs)
        finally:
            with self._running_lock:
                self._running -= 1

    async def run(self, fn, *args, **kwargs):
        """Run ``fn(*args, **kwargs)`` in a worker thread and return its result.

        Raises
        ------
        Saturated
            When ``workers + max_queue`` jobs are already admitted.
        """
        if self.pending >= self.capacity:
            wait = self._mean_s * self.pending / self.workers
            raise Saturated(max(1, math.ceil(wait)))
        self.pending += 1
        t0 = time.perf_counter()
        try:
            loop = asyncio.get_running_loop()
            return await loop.run_in_executor(self._executor,
                                              functools.partial(self._job, fn, args, kwargs))
        finally:
            self.pending -= 1
            self._mean_s = 0.9 * self._mean_s + 0.1 * (time.perf_counter() - t0)

    def shutdown(self) -> None:
        """Stop the threads (running jobs finish)."""
        self._executor.shutdown(wait=True, cancel_futures=True)


@dataclass
class StoredSurface:
    """Images of one surface kept for download: linear and display images (float32; the
    display ones in [0, 1], quantised to 8 bits when their PNG is encoded)."""

    maps: dict[str, np.ndarray]
    reference_linear: np.ndarray
    test_linear: np.ndarray
    reference_display: np.ndarray  # float32 (H, W, 3), may be the reference cache's array
    test_display: np.ndarray  # float32 (H, W, 3)
    blind_spot: object = None  # brdfdiff.blindspot.BlindSpotReport (its picture on demand)

    def nbytes(self) -> int:
        arrays = [self.reference_linear, self.test_linear, self.reference_display,
                  self.test_display, *self.maps.values()]
        if self.blind_spot is not None:
            arrays += [self.blind_spot.cell_difference, self.blind_spot.seen]
        return int(sum(a.nbytes for a in arrays))


@dataclass
class StoredResult:
    """One compare result: its JSON document and the images behind its URLs."""

    id: str
    document: dict
    surfaces: dict[str, StoredSurface]
    created: float = field(default_factory=lambda: time.monotonic())
    encoded: dict = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def nbytes(self) -> int:
        return sum(s.nbytes() for s in self.surfaces.values())


class ResultStore:
    """Bounded in-memory store: at most ``capacity`` results, each for ``ttl_s`` seconds.

    Parameters
    ----------
    capacity : int
        Results kept; the oldest is evicted first.
    ttl_s : float
        Lifetime of a result in seconds.
    max_bytes : int
        Memory budget for the kept images; the oldest results are evicted to stay under it
        (the newest is always kept).
    """

    def __init__(self, capacity: int, ttl_s: float, max_bytes: int):
        self.capacity = capacity
        self.ttl_s = ttl_s
        self.max_bytes = max_bytes
        self._items: OrderedDict[str, StoredResult] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    @staticmethod
    def new_id() -> str:
        """An unguessable result id (URL-safe)."""
        return secrets.token_urlsafe(12)

    def _expire(self, now: float) -> None:
        while self._items:
            key, item = next(iter(self._items.items()))
            if now - item.created <= self.ttl_s:
                break
            self._drop(key)

    def _drop(self, key: str) -> None:
        item = self._items.pop(key)
        self._bytes -= item.nbytes()

    def put(self, item: StoredResult) -> None:
        """Keep ``item``, evicting expired, then oldest, results to respect the bounds."""
        with self._lock:
            self._expire(time.monotonic())
            self._items[item.id] = item
            self._bytes += item.nbytes()
            while len(self._items) > self.capacity or (
                    self._bytes > self.max_bytes and len(self._items) > 1):
                self._drop(next(iter(self._items)))

    def get(self, key: str) -> StoredResult | None:
        """The result ``key``, or None when unknown or expired."""
        with self._lock:
            self._expire(time.monotonic())
            return self._items.get(key)

    def __len__(self) -> int:
        with self._lock:
            self._expire(time.monotonic())
            return len(self._items)
