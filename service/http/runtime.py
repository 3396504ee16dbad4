"""Runtime pieces of the HTTP service: the bounded work pool and the result store."""

from __future__ import annotations

import asyncio
import bisect
import concurrent.futures
import math
import queue
import secrets
import threading
import time
from collections import OrderedDict, deque
from dataclasses import dataclass, field

from brdfdiff.errors import Busy
from brdfdiff.infra.executors import default_workers
from brdfdiff.results import SurfaceResult

__all__ = ["Saturated", "ShuttingDown", "WorkPool", "surface_nbytes", "StoredResult",
           "ResultStore"]


class Saturated(Busy):
    """Every worker is busy and the wait queue is full; ``retry_after`` in seconds."""

    def __init__(self, retry_after: int, message: str | None = None):
        super().__init__(message or f"server busy, retry after {retry_after} s", retry_after)


class ShuttingDown(Saturated):
    """The service is stopping: a job that had not started, or did not finish within the
    drain time, is answered 503 (``Retry-After: 1``: another replica, or this one restarted)."""

    def __init__(self):
        super().__init__(1, "server shutting down; retry on another instance or after restart")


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
        process; ``brdfdiff serve --processes N`` passes cores / N).  Worker 0 takes every job
        that arrives while it is idle; a job it starts while ``k`` jobs run gets ``cores // k``
        numba threads (at least 1), and the other workers' jobs get one.  So a lone request
        uses every core (one client's latency is the in-process engine's) and a full pool one
        core per job.

    Notes
    -----
    A job goes to the idle worker with the lowest index, and only worker 0 runs numba's
    parallel kernels on more than one thread; the others always run them on one.  Each thread
    that starts a parallel kernel with several threads gets its own OpenMP team, and libgomp
    (numba's OpenMP layer on Linux) stops spinning between kernels, waking its threads through
    the kernel instead, as soon as the threads it manages outnumber the cores
    (``gomp_throttled_spin_count_var``, 100 spins instead of 300,000).  A second team would
    make every kernel of every later job slower; with one, a lone job keeps the in-process
    engine's speed (measured: 2-3 ms of a 25 ms compare with two workers that each had a team).

    The admission counter is only touched from the event loop thread, so it needs no lock.
    """

    def __init__(self, workers: int, max_queue: int, cores: int | None = None):
        self.workers = workers
        self.capacity = workers + max_queue
        self.pending = 0
        self.cores = max(1, int(cores or default_workers()))
        self._running = 0
        self._running_lock = threading.Lock()
        self._mean_s = 0.2
        self._lock = threading.Lock()
        self._idle: list[tuple[int, queue.SimpleQueue]] = []  # (index, inbox) of idle workers
        self._backlog: deque = deque()  # jobs waiting for a worker
        self._closed = False
        self._draining = False
        self._stopped = False
        self._awaited: set = set()  # asyncio futures of running jobs (event loop thread only)
        self._threads = []
        for k in range(workers):
            inbox = queue.SimpleQueue()
            t = threading.Thread(target=self._worker, args=(k, inbox), name=f"brdfdiff_{k}",
                                 daemon=True)
            self._threads.append((t, inbox))
            t.start()

    def _worker(self, index: int, inbox: queue.SimpleQueue) -> None:
        with self._lock:
            bisect.insort(self._idle, (index, inbox), key=lambda w: w[0])
        job = inbox.get()
        while job is not _STOP:
            future, fn, args, kwargs = job
            outcome = None
            if future.set_running_or_notify_cancel():
                try:
                    outcome = (self._job(fn, args, kwargs, index == 0), None)
                except BaseException as exc:  # noqa: BLE001 - handed to the awaiting request
                    outcome = (None, exc)
            # available again before the caller hears of the result, so the job it submits
            # next comes back to this worker (worker 0 for one client's requests)
            with self._lock:
                job = self._backlog.popleft() if self._backlog else None
                if job is None:
                    bisect.insort(self._idle, (index, inbox), key=lambda w: w[0])
            if outcome is not None:
                result, exc = outcome
                if exc is None:
                    future.set_result(result)
                else:
                    future.set_exception(exc)
                outcome = result = exc = None
            if job is None:
                job = inbox.get()

    def _submit(self, fn, args, kwargs) -> concurrent.futures.Future:
        future = concurrent.futures.Future()
        job = (future, fn, args, kwargs)
        with self._lock:
            if self._closed:
                raise ShuttingDown()
            if self._idle:
                self._idle.pop(0)[1].put(job)
            else:
                self._backlog.append(job)
        return future

    def _job(self, fn, args, kwargs, parallel: bool = True):
        # numba.set_num_threads is per calling thread; every job sets its own share, so
        # concurrent jobs never start all-core teams that spin against each other (measured:
        # a 2-thread compare takes twice its single-thread time when another runs beside it)
        import numba

        with self._running_lock:
            self._running += 1
            running = self._running
        before = numba.get_num_threads()
        try:
            threads = self.cores // running if parallel else 1
            numba.set_num_threads(max(1, min(numba.config.NUMBA_NUM_THREADS, threads)))
            return fn(*args, **kwargs)
        finally:
            numba.set_num_threads(before)  # the worker thread's count as it was
            with self._running_lock:
                self._running -= 1

    async def run(self, fn, *args, **kwargs):
        """Run ``fn(*args, **kwargs)`` in a worker thread and return its result.

        Raises
        ------
        Saturated
            When ``workers + max_queue`` jobs are already admitted.
        ShuttingDown
            When the pool is draining (:meth:`drain`): the job was not started, or it did not
            finish within the drain time (it still runs to its end on its worker).
        """
        if self.pending >= self.capacity:
            wait = self._mean_s * self.pending / self.workers
            raise Saturated(max(1, math.ceil(wait)))
        self.pending += 1
        t0 = time.perf_counter()
        awaited = asyncio.wrap_future(self._submit(fn, args, kwargs))
        self._awaited.add(awaited)
        try:
            return await awaited
        except asyncio.CancelledError:
            # the drain cancelled the future, not the request's task: answer 503
            if self._draining and not asyncio.current_task().cancelling():
                raise ShuttingDown() from None
            raise
        finally:
            self._awaited.discard(awaited)
            self.pending -= 1
            self._mean_s = 0.9 * self._mean_s + 0.1 * (time.perf_counter() - t0)

    def drain(self, grace_s: float) -> None:
        """Begin a shutdown (on the event loop thread): admit no more jobs, answer the
        waiting ones :class:`ShuttingDown` now and the running ones after ``grace_s`` seconds
        unless they finish first.  Running jobs are never interrupted; :meth:`shutdown` waits
        for them."""
        with self._lock:
            self._closed = True
            self._draining = True
            backlog, self._backlog = list(self._backlog), deque()
        for future, *_ in backlog:
            if future.set_running_or_notify_cancel():
                future.set_exception(ShuttingDown())
        if self._awaited:
            loop = asyncio.get_running_loop()
            for awaited in list(self._awaited):
                loop.call_later(grace_s, awaited.cancel)

    def shutdown(self, timeout: float | None = None) -> bool:
        """Stop the threads: waiting jobs are cancelled, running ones finish.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait for the running jobs in all (default: as long as they take).

        Returns
        -------
        bool
            True when every worker thread has ended; False when one still runs a job after
            ``timeout`` (the caller then must not finalise the interpreter under it: see
            :mod:`brdfdiff.http.server`).
        """
        with self._lock:
            first = not self._stopped
            self._stopped = self._closed = True
            backlog, self._backlog = list(self._backlog), deque()
        for future, *_ in backlog:
            future.cancel()
        if first:
            for _, inbox in self._threads:
                inbox.put(_STOP)
        deadline = None if timeout is None else time.monotonic() + timeout
        for t, _ in self._threads:
            if t is not threading.current_thread():
                t.join(None if deadline is None else max(0.0, deadline - time.monotonic()))
        return not any(t.is_alive() for t, _ in self._threads
                       if t is not threading.current_thread())


#: Tells a worker thread to exit.
_STOP = object()


def surface_nbytes(surface: SurfaceResult) -> int:
    """Bytes of the images a kept surface holds for download: its linear and display images,
    maps and blind-spot arrays (the display ones float32 in [0, 1], quantised to 8 bits only
    when their PNG is encoded; the reference's may be the reference cache's array)."""
    arrays = [surface.reference_linear, surface.test_linear, surface.reference_display,
              surface.test_display, *surface.maps.values()]
    if surface.blind_spot is not None:
        arrays += [surface.blind_spot.cell_difference, surface.blind_spot.seen]
    return int(sum(a.nbytes for a in arrays))


@dataclass
class StoredResult:
    """One compare result: its JSON document, its recipe and the images behind its URLs.

    ``surfaces`` is None once the store has let go of the images (they are recomputed from
    ``recipe`` when one is asked for); ``encoded`` keeps the PNG/EXR bytes already sent.
    """

    id: str
    document: dict
    surfaces: dict[str, SurfaceResult] | None  # the compare's own results, images kept
    recipe: dict | None = None
    created: float = field(default_factory=lambda: time.monotonic())
    encoded: dict = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def nbytes(self) -> int:
        return sum(surface_nbytes(s) for s in (self.surfaces or {}).values())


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
    image_capacity : int, optional
        Of those, how many of the newest keep their image arrays (default: all).  An older
        result keeps its document and recipe only (its ``surfaces`` become None) and its
        images are recomputed when asked for.  A client that reads numbers only then costs
        no memory per result beyond the window, and the engine reuses the freed buffers
        instead of faulting in new ones (about 7 MB per 640x480 result).
    """

    def __init__(self, capacity: int, ttl_s: float, max_bytes: int,
                 image_capacity: int | None = None):
        self.capacity = capacity
        self.ttl_s = ttl_s
        self.max_bytes = max_bytes
        self.image_capacity = capacity if image_capacity is None else max(0, image_capacity)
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

    def _release_old_images(self) -> None:
        held = 0
        for item in reversed(self._items.values()):  # newest first
            if item.surfaces is None:
                continue
            held += 1
            if held > self.image_capacity:
                self._bytes -= item.nbytes()
                item.surfaces = None

    def put(self, item: StoredResult) -> None:
        """Keep ``item``, evicting expired, then oldest, results to respect the bounds, and
        releasing the images of those beyond the newest ``image_capacity``."""
        with self._lock:
            self._expire(time.monotonic())
            if item.id in self._items:
                self._drop(item.id)
            self._items[item.id] = item
            self._bytes += item.nbytes()
            self._release_old_images()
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
