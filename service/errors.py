"""brdfdiff's errors: what a caller can act on, apart from everything else.

Every error that brdfdiff raises on purpose is a :class:`BrdfdiffError`:

* :class:`InvalidInput` (also a ``ValueError``): an argument, a file or a field is wrong; the
  message starts with what is at fault (``"resolution: 0x10 outside 1..4096"``) and ``field``
  names it when known;
* :class:`NotFound` (also a ``LookupError``): a named thing does not exist (a surface, a table
  file, a result, a stored BRDF); ``kind`` says which kind of thing;
* :class:`Busy`: the service is at capacity, try again (``retry_after`` seconds);
* :class:`Unavailable`: the service is starting or stopping.

Anything else that escapes is a bug, and each front end says so in one place:

=================  ======================  =====================  ============================
front end          InvalidInput            NotFound               anything else
=================  ======================  =====================  ============================
Python API         raised as is            raised as is           the original exception
``brdfdiff`` CLI   exit 2, one line        exit 2, one line       exit 3, traceback on stderr
``brdfdiff check``  the pair's verdict      the pair's verdict     exit 3, traceback on stderr
HTTP               422 ``{"detail"}``      404 ``{"detail"}``     500 ``{"detail",
                                                                  "request_id"}``, traceback
                                                                  logged under that id
=================  ======================  =====================  ============================

(:class:`Busy` and :class:`Unavailable` are HTTP 503 with ``Retry-After``.)  A ``KeyError``
from a missing dictionary entry, say, is therefore never reported as an unknown surface.
"""

from __future__ import annotations

__all__ = ["BrdfdiffError", "InvalidInput", "NotFound", "Busy", "Unavailable", "BuildStopped",
           "raise_if_stopped"]


class BrdfdiffError(Exception):
    """Base of the errors brdfdiff raises on purpose (see the module docstring)."""


class InvalidInput(BrdfdiffError, ValueError):
    """Bad input: the message names what is wrong and where.

    Parameters
    ----------
    message : str
    field : str, optional
        The argument, option or field at fault (``"resolution"``, ``"surfaces[1]"``).
    """

    def __init__(self, message: str = "", field: str | None = None):
        super().__init__(message)
        self.field = field


class NotFound(BrdfdiffError, LookupError):
    """A named thing does not exist.

    Parameters
    ----------
    message : str
    kind : str, optional
        What was looked up (``"surface"``, ``"table"``, ``"result"``, ``"brdf"``).
    """

    def __init__(self, message: str = "", kind: str | None = None):
        super().__init__(message)
        self.kind = kind

    def __str__(self) -> str:  # the message, not LookupError's repr of a key
        return str(self.args[0]) if self.args else ""


class Busy(BrdfdiffError):
    """The service is at capacity; ``retry_after`` seconds is a good wait."""

    def __init__(self, message: str = "server busy", retry_after: int = 1):
        super().__init__(message)
        self.retry_after = retry_after


class Unavailable(BrdfdiffError):
    """The service is starting or shutting down; ``retry_after`` seconds is a good wait."""

    def __init__(self, message: str = "service unavailable", retry_after: int = 1):
        super().__init__(message)
        self.retry_after = retry_after


class BuildStopped(Exception):
    """A long job (a table build, the warm-up) was asked to stop (its ``stop`` event was set);
    nothing was written.  Not a :class:`BrdfdiffError`: a requested stop, not a mistake."""


def raise_if_stopped(stop, message: str) -> None:
    """Raise :class:`BuildStopped` with ``message`` when the ``stop`` event (a
    :class:`threading.Event`, or None for a job that cannot be stopped) is set."""
    if stop is not None and stop.is_set():
        raise BuildStopped(message)
