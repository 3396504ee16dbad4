"""The app under uvicorn, with a bounded stop that never crashes the process.

``brdfdiff serve`` (one process) runs :func:`serve`.  On SIGINT or SIGTERM:

1. The listening socket closes (uvicorn), background builds stop after the table they are on,
   the work pool admits nothing more and answers the jobs still waiting for a worker 503
   (:meth:`brdfdiff.http.deps.ServiceState.begin_shutdown`).
2. Requests whose job runs get :data:`SHUTDOWN_GRACE_S` seconds to finish; after that they are
   answered 503 ``"server shutting down"`` (their job still runs to its end on its worker).
3. The lifespan's shutdown stops the worker threads, the background thread and the kernel
   compiling process (:meth:`~brdfdiff.http.deps.ServiceState.stop`), waiting at most
   :data:`SHUTDOWN_JOIN_S` seconds.
4. When every thread has ended the process exits normally with status 0.  When one still runs
   (a table render or a compare that takes longer than the bound), the process leaves at once
   with :func:`os._exit` (status 0, after flushing its output) instead of finalising the
   interpreter under a thread that holds h5py or numba objects (the cause of the SIGSEGV in
   ``h5py._objects.ObjectID._dealloc``).  Files are written under a temporary name and
   renamed, so an abandoned build leaves no table; it is built on the next start.

A second SIGINT forces the stop (uvicorn's "CTRL+C to force quit"): step 2 is cut short, and
steps 3 and 4 still run.  The whole stop takes at most ``SHUTDOWN_GRACE_S + SHUTDOWN_JOIN_S``
plus about a second: under :data:`SHUTDOWN_BOUND_S`.  ``docs/service.md`` documents this.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading

import uvicorn
from uvicorn.server import HANDLED_SIGNALS

__all__ = ["serve", "Server", "SHUTDOWN_GRACE_S", "SHUTDOWN_JOIN_S", "SHUTDOWN_BOUND_S"]

#: Seconds a running request gets to finish after the stop signal (then 503).
SHUTDOWN_GRACE_S = 4.0
#: Seconds the worker and background threads get after that to end.
SHUTDOWN_JOIN_S = 3.0
#: The documented bound on a whole stop, signal to exit (seconds).
SHUTDOWN_BOUND_S = 10.0

log = logging.getLogger("brdfdiff.http")


class Server(uvicorn.Server):
    """:class:`uvicorn.Server` that tells the service when a stop begins and exits with 0.

    uvicorn re-raises a captured signal once it has shut down (SIGINT then surfaces as
    KeyboardInterrupt, SIGTERM kills the process before the threads are stopped); here the
    stop is the documented exit of the service, so the signal is recorded, not re-raised.
    """

    def __init__(self, config: uvicorn.Config, service):
        super().__init__(config)
        self.service = service
        self.stop_signal: int | None = None

    @contextlib.contextmanager
    def capture_signals(self):
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        original = {sig: signal.signal(sig, self.handle_exit) for sig in HANDLED_SIGNALS}
        try:
            yield
        finally:
            for sig, handler in original.items():
                signal.signal(sig, handler)

    def handle_exit(self, sig: int, frame) -> None:
        first = self.stop_signal is None
        if first:
            self.stop_signal = sig
        super().handle_exit(sig, frame)
        if first:
            self.service.begin_shutdown(SHUTDOWN_GRACE_S)


def serve(app, *, host: str, port: int, log_level: str = "info",
          access_log: bool = False) -> int:
    """Run ``app`` (from :func:`brdfdiff.http.app.create_app`) until SIGINT or SIGTERM.

    Returns
    -------
    int
        0 after a stop by a signal; uvicorn's start-up failure (3) leaves by ``SystemExit``.
        When a thread outlives the bound, the process exits here (``os._exit(0)``) and this
        does not return.
    """
    service = app.state.service
    config = uvicorn.Config(app, host=host, port=port, log_level=log_level,
                            access_log=access_log,
                            timeout_graceful_shutdown=SHUTDOWN_GRACE_S + 1.0)
    server = Server(config, service)
    try:
        server.run()
    finally:
        # also after a forced stop, where uvicorn skips the lifespan's shutdown
        clean = service.stop(SHUTDOWN_JOIN_S)
    if not clean:
        log.warning("exiting with a thread still running (abandoned after %.0f s)",
                    SHUTDOWN_JOIN_S)
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    return 0
