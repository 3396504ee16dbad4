"""Progress of running compares: what ``GET /v1/jobs/{job}`` answers.

A client that wants to show what a long ``POST /v1/compare`` is doing names the request with
``?job=ID`` (its own id, 8 to 64 of ``A-Za-z0-9_-``) and polls ``GET /v1/jobs/ID`` while it
waits.  The phases, in order:

``receiving``
    the request body is being read and the BRDFs parsed (a large measured file takes a while);
``queued``
    waiting for a worker (every worker busy);
``preparing``
    a worker has the job: the reference side and the blind-spot domain integral;
``table``
    ``surface`` (``step`` of ``steps``) is not in memory yet and is being read or built
    (during the warm-up's background builds this is the table build);
``comparing``
    shading both BRDFs and computing the metrics and maps on ``surface``;
``publishing``
    keeping the result and making its URLs;
``done`` / ``failed``
    the response is on its way; the entry is kept :data:`KEEP_S` seconds more.

Progress lives in the process that runs the compare: behind ``--processes N`` or several
replicas a poll may reach another process and get 404 (a client then shows its own elapsed
time only).
"""

from __future__ import annotations

import re
import threading
import time
from collections import OrderedDict

__all__ = ["JOB_ID", "KEEP_S", "JobBoard", "ReportingStore"]

#: A client's job id.
JOB_ID = re.compile(r"^[A-Za-z0-9_-]{8,64}$")
#: Seconds an ended job stays readable.
KEEP_S = 60.0
#: Jobs kept at most (the oldest forgotten first).
MAX_JOBS = 512


class JobBoard:
    """The progress of the compares that named a job id, by id (thread-safe)."""

    def __init__(self, keep_s: float = KEEP_S, max_jobs: int = MAX_JOBS):
        self.keep_s = keep_s
        self.max_jobs = max_jobs
        self._jobs: OrderedDict[str, dict] = OrderedDict()
        self._lock = threading.Lock()

    def start(self, job: str | None, steps: int) -> None:
        """Begin tracking ``job`` (None: the request named none; nothing is kept)."""
        if job is None:
            return
        now = time.monotonic()
        with self._lock:
            self._expire(now)
            self._jobs.pop(job, None)
            self._jobs[job] = {"job": job, "phase": "receiving", "surface": None, "step": 0,
                               "steps": steps, "started": now, "phase_started": now,
                               "ended": None}
            while len(self._jobs) > self.max_jobs:
                self._jobs.popitem(last=False)

    def update(self, job: str | None, phase: str, **fields) -> None:
        """Enter ``phase`` (or update ``surface``/``step`` within it)."""
        if job is None:
            return
        now = time.monotonic()
        with self._lock:
            entry = self._jobs.get(job)
            if entry is None:
                return
            if entry["phase"] != phase:
                entry["phase_started"] = now
            entry["phase"] = phase
            entry.update(fields)
            if phase in ("done", "failed"):
                entry["ended"] = now

    def get(self, job: str) -> dict | None:
        """The progress of ``job`` as ``GET /v1/jobs/{job}`` answers it, or None."""
        now = time.monotonic()
        with self._lock:
            self._expire(now)
            entry = self._jobs.get(job)
            if entry is None:
                return None
            end = entry["ended"] if entry["ended"] is not None else now
            return {"job": job, "phase": entry["phase"], "surface": entry["surface"],
                    "step": entry["step"], "steps": entry["steps"],
                    "elapsed_s": round(end - entry["started"], 2),
                    "phase_elapsed_s": round(end - entry["phase_started"], 2)}

    def _expire(self, now: float) -> None:
        gone = [k for k, e in self._jobs.items()
                if e["ended"] is not None and now - e["ended"] > self.keep_s]
        for k in gone:
            del self._jobs[k]


class ReportingStore:
    """A :class:`~brdfdiff.table_store.TableStore` seen through a job: the engine asks it for
    each surface's table and shading tables in turn (``table_and_views``), where this reports
    the job's ``table`` phase (the table is not in memory: it is read or built now) and its
    ``comparing`` phase on that surface.  Everything else is the store's own."""

    def __init__(self, store, board: JobBoard, job: str, surfaces: list[str]):
        self._store = store
        self._board = board
        self._job = job
        self._surfaces = list(surfaces)

    def __getattr__(self, name):
        return getattr(self._store, name)

    def table_and_views(self, name, size=None):
        step = self._surfaces.index(name) + 1 if name in self._surfaces else 0
        state, _ = self._store.peek(name, size)
        if state != "ready":
            self._board.update(self._job, "table", surface=name, step=step)
        found = self._store.table_and_views(name, size)
        self._board.update(self._job, "comparing", surface=name, step=step)
        return found
