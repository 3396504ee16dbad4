"""The FastAPI application: a thin HTTP layer over :mod:`brdfdiff.engine`.

``create_app`` only assembles: the shared :class:`~brdfdiff.http.deps.ServiceState`, the
lifespan (start-up warm-up, pool shutdown), CORS, the error handlers
(:mod:`brdfdiff.http.errors`) and the routers (:mod:`brdfdiff.http.routers`, one per resource).
Endpoints are versioned under ``/v1``; the web viewer is served at ``/``.  All CPU work
(parsing measured files, shading, metrics, image encoding, table builds) runs in a bounded
:class:`~brdfdiff.http.runtime.WorkPool`; a full pool answers 503 with ``Retry-After``.
"""

from __future__ import annotations

import logging
import shutil
import tempfile
import threading
import time
import weakref
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles

from brdfdiff.engine import version
from brdfdiff.errors import BuildStopped
from brdfdiff.http.server import SHUTDOWN_JOIN_S
from brdfdiff.infra.allocator import tune_allocator
from brdfdiff.infra.executors import default_workers
from brdfdiff.precompute.recipes import SHIPPED
from brdfdiff.reference_cache import ReferenceCache
from brdfdiff.surface_choice import DEFAULT_BY_DOMAIN
from brdfdiff.table_store import TableStore
from brdfdiff.warmup import WarmupState, warm

from .deps import ServiceState
from .errors import ApiError, install_handlers
from .routers import ROUTERS
from .routers.service import WEB_DIR
from .runtime import ResultStore, WorkPool
from .settings import Settings
from .storage import BrdfStore, ResultDisk

__all__ = ["create_app", "app_from_env", "ApiError"]

log = logging.getLogger("brdfdiff.http")


def create_app(settings: Settings | None = None, store: TableStore | None = None,
               warmup: bool = False) -> FastAPI:
    """Build the HTTP application.

    Parameters
    ----------
    settings : Settings, optional
        Configuration (default :meth:`Settings.from_env`).
    store : TableStore, optional
        Direction tables (default: a store on ``settings.tables`` building missing tables).
    warmup : bool
        At start-up, build the tables and compile the kernels in a background thread
        (:func:`brdfdiff.warmup.warm`); until that is done ``/v1/health`` answers 503
        ``{"status": "starting", "warmup": {...}}`` and compare/render answer 503 with
        ``Retry-After``.  ``brdfdiff serve`` sets it.

    Returns
    -------
    fastapi.FastAPI
        With ``app.state.service`` (:class:`~brdfdiff.http.deps.ServiceState`).
    """
    settings = settings or Settings.from_env()
    store = store or TableStore(settings.tables, build_missing=settings.build_missing,
                                log=log.info)
    private_dir = None
    if settings.data_dir is None:
        private_dir = Path(tempfile.mkdtemp(prefix="brdfdiff-data-"))
        settings = settings.with_(data_dir=private_dir)
    data_dir = Path(settings.data_dir)
    service = ServiceState(
        settings=settings, store=store,
        pool=WorkPool(settings.workers, settings.max_queue,
                      cores=max(1, default_workers() // settings.processes)),
        results=ResultStore(settings.result_capacity, settings.result_ttl_s,
                            settings.result_max_bytes, settings.result_images),
        reference_cache=ReferenceCache(settings.reference_cache_bytes),
        readiness=WarmupState(phase="pending" if warmup else "ready"),
        brdfs=BrdfStore(data_dir / "brdfs", settings.brdf_memory_bytes,
                        settings.brdf_disk_bytes),
        result_disk=ResultDisk(data_dir / "results", settings.result_ttl_s),
        shared_results=settings.processes > 1 or private_dir is None)
    allowed = service.allowed_resolutions

    def run_warmup():
        # the paper's five tables, the default ones and the kernels first (then /v1/health
        # is ready); the other recipes and the view stacks (4-8 renders each) are built
        # after that in this thread, and a request for one meanwhile waits for that table
        # only (TableStore builds under a per-table lock).  A stop (service.stopping) ends
        # it between tables and between the views of a stack; a table being rendered is
        # finished and written whole first.
        stop = service.stopping
        names = store.names()
        # ... and the default surfaces (brdfdiff.surface_choice), which a compare naming
        # none uses
        first = [n for n in names if n in SHIPPED or n in DEFAULT_BY_DOMAIN.values()] \
            or names[:1]
        try:
            report = warm(store, surfaces=first, resolution=settings.default_resolution,
                          log=log.info, state=service.readiness, stop=stop)
            log.info("ready: %d tables in %.1f s, kernels in %.1f s", len(report["tables"]),
                     report["tables_s"], report["kernels_s"])
            t0 = time.perf_counter()
            rest = [n for n in names if n not in first]
            service.readiness.update(background="building", background_left=len(rest))
            for k, name in enumerate(rest):
                if stop.is_set():
                    raise BuildStopped("background builds stopped")
                store.get(name, settings.default_resolution, stop=stop)
                service.readiness.update(background_left=len(rest) - k - 1)
            service.readiness.update(background="done")
            log.info("the other %d tables and stacks ready in %.1f s", len(rest),
                     time.perf_counter() - t0)
        except BuildStopped:
            log.info("warm-up stopped by the shutdown (phase %s, %d background tables left; "
                     "they are built on the next start)", service.readiness.phase,
                     service.readiness.background_left)
            if service.readiness.background == "building":
                service.readiness.update(background="stopped")
        except Exception:  # serve anyway: kernels compile on demand, errors go per request
            log.exception("warm-up failed; serving without it")
            if service.readiness.background == "building":
                service.readiness.update(background="failed")

    @asynccontextmanager
    async def lifespan(_app):
        import asyncio

        service.loop = asyncio.get_running_loop()
        if warmup:
            service.background = threading.Thread(target=run_warmup, name="brdfdiff-warmup",
                                                  daemon=True)
            service.background.start()
        yield
        if not service.stop(SHUTDOWN_JOIN_S):
            log.warning("shutdown: a worker or background build still runs after %.0f s; "
                        "it is abandoned (no file is half-written: tables are written under "
                        "a temporary name, then renamed)", SHUTDOWN_JOIN_S)
        if private_dir is not None:
            shutil.rmtree(private_dir, ignore_errors=True)

    description = (
        "Compare BRDFs by shading them from precomputed per-pixel direction tables "
        "(Havran, Filip & Myszkowski 2016) and computing image metrics.\n\n"
        f"* Results of POST /v1/compare are kept in memory for "
        f"{settings.result_ttl_s:g} s ({settings.result_ttl_s / 60:g} min), at most "
        f"{settings.result_capacity} of them (oldest "
        "evicted first); their images are at GET /v1/results/{id}/{image}.png|.exr.\n"
        f"* Each uploaded BRDF file is capped at {settings.max_upload_bytes // (1024 * 1024)} "
        "MiB after gzip decompression (BRDFDIFF_MAX_UPLOAD_MB; a MERL file is 33.4 MiB), a "
        f"whole request body at {settings.max_body_bytes // (1024 * 1024)} MiB as sent "
        "(BRDFDIFF_MAX_BODY_MB), JSON bodies and parts at "
        f"{settings.max_json_bytes // 1024} KiB; beyond, 413.  Files may be gzip-compressed "
        "(.gz part, or Content-Encoding: gzip).\n"
        "* POST /v1/brdfs stores a measured file once (content-addressed, id sha256:...); "
        "compare, batch and render then take {\"id\": \"sha256:...\"} wherever a BRDF goes. "
        f"The store keeps {settings.brdf_memory_bytes // (1024 * 1024)} MiB parsed in memory "
        f"and {settings.brdf_disk_bytes // (1024 * 1024)} MiB of files on disk "
        "(least recently used evicted: 404 \"upload it again\").\n"
        f"* POST /v1/compare/batch: one reference, up to {settings.max_batch} tests "
        "(BRDFDIFF_MAX_BATCH).\n"
        "* Results, maps and uploads live in a directory every process shares "
        "(BRDFDIFF_DATA_DIR), so a map URL works whichever process answers.\n"
        f"* Resolutions: {', '.join(allowed)}.\n"
        f"* CPU work runs on {settings.workers} worker thread(s) with at most "
        f"{settings.max_queue} waiting jobs; beyond that 503 with Retry-After.\n"
        + ("* A reference compared on the same table again reuses its render and display "
           f"images (up to {settings.reference_cache_bytes // (1024 * 1024)} MiB, "
           "BRDFDIFF_REFERENCE_CACHE_MB); results are identical either way.\n"
           if settings.reference_cache_bytes else
           "* The reference cache is off (BRDFDIFF_REFERENCE_CACHE_MB=0).\n") +
        "* When the server has a token (BRDFDIFF_TOKEN), POST endpoints need "
        "`Authorization: Bearer <token>` (401 otherwise).\n"
        "* Errors are `{\"detail\": \"...\"}` naming the field or file at fault."
    )
    app = FastAPI(title="brdfdiff", version=version(), description=description,
                  lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.service = service
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=list(settings.cors_origins),
                           allow_methods=["GET", "HEAD", "POST"],
                           allow_headers=["Authorization", "Content-Type", "If-None-Match"],
                           expose_headers=["ETag", "Retry-After", "Content-Length"])
    install_handlers(app)
    for router in ROUTERS:
        app.include_router(router)
    app.mount("/web", StaticFiles(directory=WEB_DIR), name="web")
    _offline_docs(app)
    if private_dir is not None:  # also when the lifespan never runs (an app never started)
        weakref.finalize(app, shutil.rmtree, str(private_dir), True)
    return app


#: Where ``/docs`` and ``/redoc`` load Swagger UI's and ReDoc's files from: the package
#: ``fastapi-offline`` (``fastapi_offline/static``), served by this app under this path.
DOCS_ASSETS = "/docs-assets"


def _offline_docs(app: FastAPI) -> None:
    """``/docs`` (Swagger UI) and ``/redoc`` with their scripts, styles and icon served by
    this app from the installed ``fastapi-offline`` package, not from a CDN: the pages work
    on a machine without internet access.  ReDoc's page asks for no web fonts."""
    import fastapi_offline
    from fastapi.openapi.docs import (
        get_redoc_html,
        get_swagger_ui_html,
        get_swagger_ui_oauth2_redirect_html,
    )

    static = Path(fastapi_offline.__file__).resolve().parent / "static"
    app.mount(DOCS_ASSETS, StaticFiles(directory=static), name="docs-assets")
    redirect = "/docs/oauth2-redirect"

    def root(request: Request) -> str:
        return request.scope.get("root_path", "").rstrip("/")

    @app.get("/docs", include_in_schema=False)
    async def swagger_ui(request: Request):
        r = root(request)
        return get_swagger_ui_html(
            openapi_url=r + app.openapi_url, title=f"{app.title} - Swagger UI",
            swagger_js_url=f"{r}{DOCS_ASSETS}/swagger-ui-bundle.js",
            swagger_css_url=f"{r}{DOCS_ASSETS}/swagger-ui.css",
            swagger_favicon_url=f"{r}{DOCS_ASSETS}/favicon.png",
            oauth2_redirect_url=r + redirect)

    @app.get(redirect, include_in_schema=False)
    async def swagger_ui_redirect():
        return get_swagger_ui_oauth2_redirect_html()

    @app.get("/redoc", include_in_schema=False)
    async def redoc(request: Request):
        r = root(request)
        page = get_redoc_html(
            openapi_url=r + app.openapi_url, title=f"{app.title} - ReDoc",
            redoc_js_url=f"{r}{DOCS_ASSETS}/redoc.standalone.js",
            redoc_favicon_url=f"{r}{DOCS_ASSETS}/favicon.png", with_google_fonts=False)
        # ReDoc's script shows its maker's logo from cdn.redoc.ly: images from this server
        # only, so the page asks nothing of the internet
        page.headers["Content-Security-Policy"] = "img-src 'self' data:"
        return page


def app_from_env() -> FastAPI:
    """Application factory for process managers (``uvicorn --factory --workers N``, gunicorn
    with uvicorn workers): settings from ``BRDFDIFF_*``; the warm-up runs unless
    ``BRDFDIFF_WARMUP=0``.  Give every process the same ``BRDFDIFF_DATA_DIR``.

    A process that runs this factory is a brdfdiff service process, so, like the ``brdfdiff``
    command, it tunes the C heap.  :func:`create_app` alone, for a program that mounts the
    app in its own process, does not.
    """
    import os

    tune_allocator()
    return create_app(Settings.from_env(),
                      warmup=os.environ.get("BRDFDIFF_WARMUP", "1").strip() != "0")
