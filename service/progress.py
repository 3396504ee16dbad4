"""Progress of long work (first-use kernels, table builds, rankings), told to whoever waits.

A library does not configure logging, so brdfdiff says what it is doing in two ways:

* ``logging`` (logger ``brdfdiff`` and its children): one INFO line when a phase starts and
  one when it ends, with its duration; DEBUG lines in between.  The ``brdfdiff`` command
  prints these on stderr (``brdfdiff.cli``), so a CI log gets one line per phase.
* a progress bar (tqdm: the notebook widget in Jupyter, a text bar on a terminal) when the
  caller can see one: stderr is a terminal, or the code runs in an IPython kernel.  Nothing
  is drawn in a pipe, a CI log or under pytest's capture.

Nothing here changes the caller's process (no handler is added to any logger, no setting of
tqdm is changed).
"""

from __future__ import annotations

import logging
import sys
import time

__all__ = ["Progress", "interactive"]


def interactive() -> bool:
    """Whether a progress bar can be seen: stderr is a terminal, or an IPython kernel (a
    notebook) runs this code."""
    try:
        if sys.stderr is not None and sys.stderr.isatty():
            return True
    except (AttributeError, ValueError):  # a closed or replaced stream
        return False
    shell = sys.modules.get("IPython")
    if shell is None:
        return False
    try:
        ip = shell.get_ipython()
    except Exception:  # noqa: BLE001 - no shell, no bar
        return False
    # a notebook's shell (ipykernel's ZMQInteractiveShell) has a kernel; a terminal
    # IPython has a terminal stderr, seen above
    return ip is not None and getattr(ip, "kernel", None) is not None


class Progress:
    """One phase of long work: its start and end logged, a bar where it can be seen.

    Parameters
    ----------
    what : str
        The phase, in words (``"compiling kernels"``); starts every log line.
    total : int
        Steps in all (kernels, tables, surfaces).
    unit : str
        What a step is, for the bar.
    logger : logging.Logger, optional
        Where the lines go (default ``brdfdiff``).
    bar : bool, optional
        Draw a bar (default: :func:`interactive`).

    Use as a context manager; :meth:`step` after each step.
    """

    def __init__(self, what: str, total: int, unit: str = "step",
                 logger: logging.Logger | None = None, bar: bool | None = None):
        self.what, self.total, self.unit = what, int(total), unit
        self.log = logger or logging.getLogger("brdfdiff")
        self.done = 0
        self._bar_wanted = interactive() if bar is None else bar
        self._bar = None
        self._t0 = time.perf_counter()

    def __enter__(self) -> Progress:
        self._t0 = time.perf_counter()
        self.log.info("%s: %d %s%s", self.what, self.total, self.unit,
                      "" if self.total == 1 else "s")
        if self._bar_wanted:
            try:
                from tqdm.auto import tqdm

                self._bar = tqdm(total=self.total, desc=f"brdfdiff: {self.what}",
                                 unit=self.unit, file=sys.stderr, leave=False)
            except Exception:  # noqa: BLE001 - no bar is no reason to fail the work
                self._bar = None
        return self

    def step(self, current: str = "", n: int = 1) -> None:
        """``n`` steps done; ``current`` names the last one."""
        self.done += n
        self.log.debug("%s: %d/%d %s (%.1f s)", self.what, self.done, self.total, current,
                       self.elapsed)
        if self._bar is not None:
            if current:
                self._bar.set_postfix_str(current[:40], refresh=False)
            self._bar.update(n)

    @property
    def elapsed(self) -> float:
        """Seconds since the phase started."""
        return time.perf_counter() - self._t0

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._bar is not None:
            self._bar.close()
        if exc_type is None:
            self.log.info("%s: done in %.1f s", self.what, self.elapsed)
        else:
            self.log.info("%s: stopped after %d/%d (%s)", self.what, self.done, self.total,
                          exc_type.__name__)
