"""The execution seam of the gate: ``executor.map(fn, tasks) -> results in task order``.

Every way of running pairs (in-process, a local process pool, later a Dask cluster) implements
:class:`Executor`; the runner only ever calls :meth:`Executor.map`.  ``fn`` must be a picklable
top-level function and ``tasks`` picklable values; ``on_done`` is called in the calling process
once per finished task (in completion order), e.g. to advance a progress bar.

A Dask executor would be ``client.map(fn, tasks)`` then ``client.gather`` (with
``distributed.as_completed`` driving ``on_done``).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from typing import Protocol

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "make_executor", "default_workers"]


class Executor(Protocol):
    """Anything that maps a function over tasks and returns the results in task order."""

    def map(self, fn: Callable, tasks: Sequence, on_done: Callable[[], None] | None = None
            ) -> list:
        """Run ``fn(task)`` for every task; results in the order of ``tasks``."""
        ...


class SerialExecutor:
    """Run every task in the calling process, one after the other."""

    workers = 1

    def map(self, fn, tasks, on_done=None) -> list:
        """See :class:`Executor`."""
        out = []
        for t in tasks:
            out.append(fn(t))
            if on_done:
                on_done()
        return out


def _init_worker(threads: int) -> None:
    """Worker initializer: limit numba's threads so K workers do not oversubscribe the CPUs."""
    try:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    except Exception:  # numba missing or threading layer unavailable: keep its default
        pass


class ProcessExecutor:
    """A :class:`concurrent.futures.ProcessPoolExecutor` behind the :class:`Executor` seam.

    Parameters
    ----------
    workers : int
        Worker processes.
    start_method : str, optional
        ``multiprocessing`` start method; default ``"forkserver"`` on POSIX (workers fork from a
        clean server that preloads the engine, so no numba thread pool is ever forked) and
        ``"spawn"`` elsewhere.
    preload : sequence of str
        Modules the fork server imports once (``forkserver`` only).
    """

    def __init__(self, workers: int, start_method: str | None = None,
                 preload: Sequence[str] = ("service.gate.runner",)):
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        if start_method is None:
            start_method = "forkserver" if sys.platform != "win32" else "spawn"
        self._ctx = multiprocessing.get_context(start_method)
        if start_method == "forkserver":
            self._ctx.set_forkserver_preload(list(preload))
        self._threads = max(1, default_workers() // workers)

    def map(self, fn, tasks, on_done=None) -> list:
        """See :class:`Executor`.  The first exception raised by a task cancels the rest and
        is re-raised."""
        tasks = list(tasks)
        if not tasks:
            return []
        results: list = [None] * len(tasks)
        with ProcessPoolExecutor(max_workers=min(self.workers, len(tasks)), mp_context=self._ctx,
                                 initializer=_init_worker, initargs=(self._threads,)) as pool:
            futures = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
            pending = set(futures)
            try:
                while pending:
                    done, pending = wait(pending, return_when=FIRST_EXCEPTION)
                    for f in done:
                        results[futures[f]] = f.result()
                        if on_done:
                            on_done()
            except BaseException:
                for f in pending:
                    f.cancel()
                raise
        return results


def default_workers() -> int:
    """CPUs usable by this process (affinity-aware)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def make_executor(workers: int | None = None, n_tasks: int | None = None) -> Executor:
    """The executor for ``--workers``: serial for one worker or one task, else a process pool.

    Parameters
    ----------
    workers : int, optional
        Worker processes (default :func:`default_workers`).
    n_tasks : int, optional
        Number of tasks; no more workers than tasks are started.
    """
    k = workers or default_workers()
    if n_tasks is not None:
        k = min(k, max(1, n_tasks))
    return SerialExecutor() if k <= 1 else ProcessExecutor(k)
