"""The one execution seam of brdfdiff: ``executor.map(fn, tasks) -> results in task order``.

Used by ``brdfdiff check`` (one task per pair) and ``brdfdiff tables optimize`` (one task per
evaluation).  Three implementations:

* :class:`SerialExecutor`: in this process.
* :class:`ProcessExecutor`: K local worker processes (a persistent
  :class:`~concurrent.futures.ProcessPoolExecutor`, ``forkserver`` on POSIX so no numba thread
  pool is ever forked; numba threads split between the workers).
* :class:`DaskExecutor`: the same tasks on a Dask ``distributed`` cluster
  (``--scheduler tcp://HOST:PORT``).  Dask is imported lazily and is only needed for this one
  (``pip install brdfdiff[dask]``).

Contract of ``map(fn, tasks, on_done=None, shared=None)``:

* ``fn`` is a picklable top-level function, **pure and idempotent** (same task, same result, no
  side effects that matter when it runs twice): a task whose worker dies is simply run again.
* Results come back in the order of ``tasks`` (collected by task, never by completion), so a
  run's output does not depend on the number of workers or on which worker ran what.
* ``on_done()`` is called in the calling process once per finished task (progress bars).
* ``shared`` (optional): one read-only object every task needs (loaded direction tables,
  measured BRDFs).  It is shipped to each worker **once** - not once per task - and ``fn`` is
  called as ``fn(task, shared)``: serial passes it directly, the process pool hands it to each
  worker process in its initializer, Dask scatters it with ``client.scatter(...,
  broadcast=True)`` (a worker that joins later, e.g. one restarted after a crash, fetches it
  from a peer).  Without ``shared``, ``fn(task)``.

The first exception raised by a task cancels the remaining ones and is re-raised.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from typing import Protocol

from brdfdiff.errors import InvalidInput

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor",
           "default_workers", "DASK_MISSING"]

#: Message of the error raised when ``--scheduler`` is used without Dask installed.
DASK_MISSING = ("--scheduler needs Dask distributed: pip install 'brdfdiff[dask]' "
                "(or pip install 'dask[distributed]')")


class Executor(Protocol):
    """Anything that maps a function over tasks and returns the results in task order."""

    workers: int

    def map(self, fn: Callable, tasks: Sequence, on_done: Callable[[], None] | None = None,
            shared=None) -> list:
        """``[fn(t) for t in tasks]`` (``fn(t, shared)`` with ``shared``), in task order."""
        ...

    def close(self) -> None: ...


def default_workers() -> int:
    """CPUs usable by this process (affinity-aware): the one CPU count of brdfdiff (the
    executors, the service's worker threads, the prebuild's processes)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _set_numba_threads(threads: int) -> None:
    """Limit numba's threads (thread-local in numba) so workers do not oversubscribe the CPUs."""
    try:
        import numba

        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    except Exception:  # numba missing or threading layer unavailable: keep its default
        pass


class _Base:
    workers = 1

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class SerialExecutor(_Base):
    """Run every task in the calling process, one after the other."""

    workers = 1

    def map(self, fn, tasks, on_done=None, shared=None) -> list:
        """See :class:`Executor`."""
        out = []
        for t in tasks:
            out.append(fn(t) if shared is None else fn(t, shared))
            if on_done:
                on_done()
        return out


# ------------------------------------------------------------------------- local processes
_WORKER_SHARED = None


def _init_worker(threads: int, shared, preload: Sequence[str] = ()) -> None:
    """Process-pool initializer: numba threads, the run's shared object (sent once) and the
    modules to import before the first task.

    A worker ignores SIGINT: Ctrl-C in a terminal reaches every process of the foreground
    group, and only the parent should react (it terminates its workers, see
    :meth:`ProcessExecutor.map`), not each worker with a traceback of its own.
    """
    global _WORKER_SHARED
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _leave_on_sigterm)
    _set_numba_threads(threads)
    _WORKER_SHARED = shared
    import importlib

    for module in preload:
        importlib.import_module(module)


def _leave_on_sigterm(signum, _frame) -> None:
    """A worker terminated by its parent (:meth:`ProcessExecutor.terminate`): release this
    process's semaphores (numba's threading-layer lock among them), then leave at once.  The
    default action would kill it before they are unregistered, and multiprocessing's resource
    tracker would then warn of "leaked semaphore objects" on the user's terminal."""
    import multiprocessing.util

    multiprocessing.util._run_finalizers(0)  # what a worker runs when it exits normally
    os._exit(128 + signum)


def _call_with_shared(fn, task):
    return fn(task, _WORKER_SHARED)


class ProcessExecutor(_Base):
    """K local worker processes behind the :class:`Executor` seam.

    The pool is started on the first :meth:`map` and kept for later calls (the optimizer maps
    one round at a time); it is restarted only when ``shared`` changes.  Call :meth:`close` (or
    use it as a context manager) when done.

    Parameters
    ----------
    workers : int
        Worker processes.
    start_method : str, optional
        ``multiprocessing`` start method; default ``"forkserver"`` on POSIX (workers fork from a
        clean server, not from this process and its threads) and ``"spawn"`` elsewhere.
    preload : sequence of str
        Modules each worker imports when it starts, before its first task.  (Not the fork
        server's preload list: that is one setting of the whole calling process, which a
        library does not change.)
    threads_per_worker : int, optional
        numba threads per worker (default: usable cores // workers).
    """

    def __init__(self, workers: int, start_method: str | None = None,
                 preload: Sequence[str] = ("brdfdiff.precompute.optimize",),
                 threads_per_worker: int | None = None):
        if workers < 1:
            raise InvalidInput(f"workers must be >= 1, got {workers}")
        self.workers = int(workers)
        if start_method is None:
            start_method = "forkserver" if sys.platform != "win32" else "spawn"
        self._ctx = multiprocessing.get_context(start_method)
        self._preload = tuple(preload)
        self._threads = threads_per_worker or max(1, default_workers() // self.workers)
        self._pool: ProcessPoolExecutor | None = None
        self._shared = None  # held, so that ``is`` below can never match a recycled object

    def _get_pool(self, shared) -> ProcessPoolExecutor:
        if self._pool is not None and self._shared is not shared:
            self.close()
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=self._ctx,
                                             initializer=_init_worker,
                                             initargs=(self._threads, shared, self._preload))
            self._shared = shared
        return self._pool

    def map(self, fn, tasks, on_done=None, shared=None) -> list:
        """See :class:`Executor`."""
        tasks = list(tasks)
        if not tasks:
            return []
        pool = self._get_pool(shared)
        call = fn if shared is None else _call_with_shared
        args = (lambda t: (t,)) if shared is None else (lambda t: (fn, t))
        results: list = [None] * len(tasks)
        futures = {pool.submit(call, *args(t)): i for i, t in enumerate(tasks)}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_EXCEPTION)
                for f in done:
                    results[futures[f]] = f.result()
                    if on_done:
                        on_done()
        except BaseException as exc:
            for f in pending:
                f.cancel()
            if isinstance(exc, KeyboardInterrupt):
                self.terminate()  # the running tasks are abandoned, not waited for
            raise
        return results

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            self._shared = None

    def terminate(self) -> None:
        """Stop the worker processes now (SIGTERM), abandoning their tasks, and reap them."""
        if self._pool is None:
            return
        processes = list(getattr(self._pool, "_processes", {}).values())
        for proc in processes:
            proc.terminate()
        for proc in processes:
            proc.join(5)
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None
        self._shared = None


# ------------------------------------------------------------------------- Dask distributed
def _dask_call(task, fn=None, shared=None, threads=1):
    """The task function on a Dask worker (top level, so it pickles by reference)."""
    _set_numba_threads(threads)
    return fn(task) if shared is None else fn(task, shared)


def _probe(address: str, timeout: float) -> None:
    """Fail fast (``ValueError``) when nothing listens at a ``tcp://HOST:PORT`` address, instead
    of waiting for the client's connection timeout."""
    import socket
    from urllib.parse import urlsplit

    if not address.startswith("tcp://"):
        return
    try:
        parts = urlsplit(address)
        host, port = parts.hostname, parts.port
    except ValueError:
        raise InvalidInput(f"--scheduler {address}: not a tcp://HOST:PORT address") from None
    if not host or not port:
        raise InvalidInput(f"--scheduler {address}: not a tcp://HOST:PORT address")
    try:
        socket.create_connection((host, port), timeout=min(timeout, 10.0)).close()
    except OSError as exc:
        raise InvalidInput(f"--scheduler {address}: cannot connect "
                         f"({exc.strerror or exc.__class__.__name__})") from None


class DaskExecutor(_Base):
    """The tasks on a Dask ``distributed`` cluster.

    Every task is submitted with ``pure=True`` (its key is a hash of function and task, so a
    resubmitted or recomputed task is the same task) and ``retries``; the scheduler reruns the
    tasks of a worker that dies (up to ``distributed.scheduler.allowed-failures`` times per
    task).  Results are gathered by future, in task order, so a lost worker neither loses nor
    duplicates a result.

    Parameters
    ----------
    scheduler : str or distributed.Client
        Scheduler address (``tcp://HOST:PORT``) or an existing client (not closed here).
    retries : int
        Reruns of a task that raised (transient errors, e.g. a worker's file system).
    threads_per_task : int
        numba threads a task may use (default 1: one task per Dask worker thread; start
        workers with ``--nthreads 1 --nworkers <cores>``).
    timeout : float
        Seconds to wait for the scheduler.
    """

    def __init__(self, scheduler, retries: int = 2, threads_per_task: int = 1,
                 timeout: float = 30.0):
        try:
            import distributed
        except ImportError:
            raise InvalidInput(DASK_MISSING) from None
        if isinstance(scheduler, distributed.Client):
            self.client = scheduler
            self._own = False
        else:
            _probe(str(scheduler), timeout)
            try:
                self.client = distributed.Client(scheduler, timeout=timeout,
                                                 set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise InvalidInput(f"--scheduler {scheduler}: cannot connect ({exc})") from None
            self._own = True
        self.address = self.client.scheduler.address
        self.retries = int(retries)
        self.threads_per_task = int(threads_per_task)

    @property
    def workers(self) -> int:
        """Worker threads of the cluster now (Dask runs one task per thread)."""
        info = self.client.scheduler_info()
        return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))

    def map(self, fn, tasks, on_done=None, shared=None) -> list:
        """See :class:`Executor`."""
        from distributed import as_completed

        tasks = list(tasks)
        if not tasks:
            return []
        client = self.client
        shared_f = None
        if shared is not None:
            [shared_f] = client.scatter([shared], broadcast=True, hash=False)
        futures = client.map(_dask_call, tasks, fn=fn, shared=shared_f,
                             threads=self.threads_per_task, pure=True, retries=self.retries)
        try:
            for f in as_completed(futures, loop=client.loop):
                if f.status == "error":
                    f.result()  # raises the task's exception
                if on_done:
                    on_done()
            return client.gather(futures)
        except BaseException:
            client.cancel(futures)
            raise
        finally:
            del futures
            if shared_f is not None:
                shared_f.release()

    def close(self) -> None:
        if self._own and self.client is not None:
            self.client.close()
        self.client = None


def make_executor(workers: int | None = None, n_tasks: int | None = None,
                  scheduler: str | None = None,
                  preload: Sequence[str] = ("brdfdiff.precompute.optimize",),
                  retries: int = 2) -> Executor:
    """The executor for ``--workers`` / ``--scheduler``.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (default :func:`default_workers`); 1 means in-process.
        Ignored with ``scheduler``.
    n_tasks : int, optional
        Number of tasks; no more local workers than tasks are started.
    scheduler : str, optional
        Dask scheduler address (``tcp://HOST:PORT``): run on that cluster.
    preload : sequence of str
        Modules each local worker imports when it starts.
    retries : int
        Dask: reruns of a task that raised.
    """
    if scheduler:
        return DaskExecutor(scheduler, retries=retries)
    k = workers or default_workers()
    if k < 1:
        raise InvalidInput(f"workers must be >= 1, got {k}")
    if n_tasks is not None:
        k = min(k, max(1, n_tasks))
    return SerialExecutor() if k <= 1 else ProcessExecutor(k, preload=preload)
