"""The gate's view of the one execution seam, :mod:`brdfdiff.infra.executors`.

Only the defaults differ: each local worker process imports the gate (and so the engine and
numba) when it starts.  ``--scheduler tcp://HOST:PORT`` runs the same pairs on a Dask
cluster (:class:`~brdfdiff.infra.executors.DaskExecutor`).
"""

from __future__ import annotations

from collections.abc import Sequence

from brdfdiff.infra import executors as _execution
from brdfdiff.infra.executors import DaskExecutor, Executor, SerialExecutor, default_workers

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor",
           "default_workers", "PRELOAD"]

#: Modules each local worker imports when it starts.
PRELOAD = ("brdfdiff.gate.runner",)


class ProcessExecutor(_execution.ProcessExecutor):
    """:class:`brdfdiff.infra.executors.ProcessExecutor` preloading the gate."""

    def __init__(self, workers: int, start_method: str | None = None,
                 preload: Sequence[str] = PRELOAD, threads_per_worker: int | None = None):
        super().__init__(workers, start_method, preload, threads_per_worker)


def make_executor(workers: int | None = None, n_tasks: int | None = None,
                  scheduler: str | None = None) -> Executor:
    """:func:`brdfdiff.infra.executors.make_executor` with the gate's preload."""
    return _execution.make_executor(workers, n_tasks, scheduler=scheduler, preload=PRELOAD)
