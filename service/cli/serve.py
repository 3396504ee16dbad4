"""``brdfdiff serve``: build missing tables, then run the HTTP service with uvicorn.

With ``--processes N`` (N > 1) uvicorn's process manager runs N worker processes that accept
on one shared listening socket; each builds its app with
:func:`brdfdiff.http.app.app_from_env` from the ``BRDFDIFF_*`` variables set here, and all share
one data directory (``BRDFDIFF_DATA_DIR``, or a temporary one made here and removed at exit),
so results, map URLs and uploaded BRDFs work whichever process answers.
"""

from __future__ import annotations

import logging
import os
import shutil
import sys
import tempfile

from brdfdiff.infra.executors import default_workers

from .types import positive_int

__all__ = ["register"]


def _cmd_serve(args) -> int:
    from brdfdiff.http.app import create_app  # deferred: start-up time of the command line
    from brdfdiff.http.server import serve  # deferred: start-up time of the command line
    from brdfdiff.http.settings import Settings  # deferred: start-up time of the command line
    from brdfdiff.table_store import TableStore  # deferred: start-up time of the command line

    settings = Settings.from_env(tables=args.tables, workers=args.workers,
                                 processes=args.processes)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    log = logging.getLogger("brdfdiff.http")
    store = TableStore(settings.tables, build_missing=settings.build_missing, log=log.info)
    size = settings.default_resolution
    names = store.names()
    missing = [n for n in names if not store.path(n, size).is_file()]
    label = f"{size[0]}x{size[1]}" if size else "recipe size"
    if args.no_warmup:
        log.info("warm-up off: tables build and kernels compile on first use")
    else:
        log.info("starting: warm-up in the background (%d of %d tables to build at %s in %s, "
                 "then the kernels); /v1/health answers 503 until it is ready",
                 len(missing), len(names), label, store.directory)
    if settings.processes > 1:
        return _serve_processes(args, settings, store, log)
    app = create_app(settings, store=store, warmup=not args.no_warmup)
    log.info("serving on http://%s:%d (docs at /docs, viewer at /)", args.host, args.port)
    return serve(app, host=args.host, port=args.port, log_level=args.log_level,
                 access_log=args.access_log)


def _serve_processes(args, settings, store, log) -> int:
    """Run ``settings.processes`` uvicorn worker processes on one port."""
    import uvicorn

    from brdfdiff.http.server import SHUTDOWN_GRACE_S  # deferred: start-up time of the command line

    n = settings.processes
    private = None
    data_dir = settings.data_dir
    if data_dir is None:
        private = tempfile.mkdtemp(prefix="brdfdiff-data-")
        data_dir = private
    if not args.no_warmup:  # build missing tables once, here, not in every process
        for name in store.names():
            store.get(name, settings.default_resolution)
    env = {"BRDFDIFF_TABLES": str(store.directory), "BRDFDIFF_DATA_DIR": str(data_dir),
           "BRDFDIFF_PROCESSES": str(n), "BRDFDIFF_WORKERS": str(settings.workers),
           "BRDFDIFF_WARMUP": "0" if args.no_warmup else "1"}
    if "NUMBA_NUM_THREADS" not in os.environ:  # each process's OpenMP team: its cores only
        env["NUMBA_NUM_THREADS"] = str(max(1, default_workers() // n))
    os.environ.update(env)
    log.info("serving on http://%s:%d with %d processes x %d worker thread(s), %s numba "
             "thread(s) each; shared data directory %s", args.host, args.port, n,
             settings.workers, os.environ["NUMBA_NUM_THREADS"], data_dir)
    try:
        uvicorn.run("brdfdiff.http.app:app_from_env", factory=True, workers=n, host=args.host,
                    port=args.port, log_level=args.log_level, access_log=args.access_log,
                    timeout_graceful_shutdown=SHUTDOWN_GRACE_S + 1.0)
    finally:
        if private is not None:
            shutil.rmtree(private, ignore_errors=True)
    return 0


def register(sub) -> None:
    """Add the ``serve`` subcommand to the ``brdfdiff`` subparsers ``sub``."""
    s = sub.add_parser(
        "serve", help="run the HTTP service and web viewer",
        description="Serve the brdfdiff HTTP API (/v1, OpenAPI at /docs) and the web viewer "
        "(/). At start-up it builds missing tables and compiles its kernels in the background "
        "(see brdfdiff warmup); /v1/health answers 503 'starting' until then. Settings from "
        "BRDFDIFF_* environment variables (BRDFDIFF_TOKEN, BRDFDIFF_CORS_ORIGINS, "
        "BRDFDIFF_MAX_UPLOAD_MB, "
        "BRDFDIFF_MAX_BODY_MB, BRDFDIFF_WORKERS, BRDFDIFF_MAX_QUEUE, "
        "BRDFDIFF_DEFAULT_RESOLUTION, BRDFDIFF_REFERENCE_CACHE_MB, BRDFDIFF_DATA_DIR, "
        "BRDFDIFF_BRDF_MEMORY_MB, BRDFDIFF_BRDF_DISK_MB, BRDFDIFF_MAX_BATCH, ...; see "
        "docs/service.md). Limits: each uploaded BRDF file 64 MiB after gzip decompression "
        "(a MERL file is 33.4 MiB), a whole body 160 MiB.",
    )
    s.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    s.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    s.add_argument("--tables", metavar="DIR",
                   help="table directory (default: BRDFDIFF_TABLES or the user cache)")
    s.add_argument("--workers", type=positive_int,
                   help="CPU worker threads per process (default: cores / processes)")
    s.add_argument("--processes", type=positive_int,
                   help="server processes accepting on the one port (default 1, or "
                   "BRDFDIFF_PROCESSES); they share results, map URLs and uploaded BRDFs "
                   "through BRDFDIFF_DATA_DIR (default: a temporary directory made for them); "
                   "each gets cores / N numba threads. Equivalent: uvicorn --factory "
                   "brdfdiff.http.app:app_from_env --workers N with BRDFDIFF_DATA_DIR set")
    s.add_argument("--log-level", default="info",
                   choices=("critical", "error", "warning", "info", "debug"))
    s.add_argument("--access-log", action="store_true", help="log every request")
    s.add_argument("--no-warmup", action="store_true",
                   help="answer at once; build tables and compile kernels on first use "
                   "(default: do both first, with /v1/health 503 'starting' meanwhile)")
    s.set_defaults(func=_cmd_serve)
