"""The service's shared state and the FastAPI dependencies that hand it to the routers.

:class:`ServiceState` holds what every request shares: settings, the table store, the work
pool, the result store, the reference cache and the start-up readiness.  ``create_app`` puts
one on ``app.state.service``; routers receive it, or a part of it, through the dependencies
below (``Annotated[..., Depends(...)]``), never through closures, so a route can be tested or
overridden on its own (``app.dependency_overrides``).
"""

from __future__ import annotations

import secrets
import threading
from dataclasses import dataclass, field
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from brdfdiff.errors import InvalidInput, NotFound
from brdfdiff.reference_cache import ReferenceCache
from brdfdiff.table_store import TableStore
from brdfdiff.validation import parse_resolution
from brdfdiff.warmup import WarmupState, stop_helper

from .errors import ApiError
from .progress import JobBoard
from .runtime import ResultStore, WorkPool
from .settings import Settings
from .storage import BrdfStore, ResultDisk

__all__ = ["ServiceState", "get_service", "Service", "require_token", "require_ready"]


#: A ``WxH`` query value.


@dataclass
class ServiceState:
    """Everything the requests of one app share.

    Attributes
    ----------
    settings : Settings
    store : TableStore
        Direction tables (built on demand).
    pool : WorkPool
        Bounded CPU workers; a full queue raises ``Saturated`` (503).
    results : ResultStore
        Kept compare results and their images.
    reference_cache : ReferenceCache
        Reused reference renders (``BRDFDIFF_REFERENCE_CACHE_MB``).
    readiness : WarmupState
        The start-up warm-up; compare and render answer 503 until it is ready.
    brdfs : BrdfStore
        Uploaded measured BRDFs (memory LRU over ``data_dir/brdfs``, shared by processes).
    result_disk : ResultDisk
        Result records and encoded images in ``data_dir/results`` (shared by processes): a
        result kept by another process, or evicted from this one's memory, is answered from
        its record, its images recomputed from its recipe.
    shared_results : bool
        Whether results are also written to ``result_disk`` as they are made: when other
        processes or replicas may be asked for them (``--processes`` > 1 or a
        ``BRDFDIFF_DATA_DIR`` given).  A lone process keeps them in memory only (the write
        costs about 1.5 ms per compare).
    jobs : JobBoard
        Progress of the compares that named a job id (``GET /v1/jobs/{job}``,
        :mod:`brdfdiff.http.progress`).
    """

    settings: Settings
    store: TableStore
    pool: WorkPool
    results: ResultStore
    reference_cache: ReferenceCache
    readiness: WarmupState
    brdfs: BrdfStore
    result_disk: ResultDisk
    shared_results: bool = True
    jobs: JobBoard = field(default_factory=JobBoard)
    csv_cache: dict = field(default_factory=dict)
    csv_lock: threading.Lock = field(default_factory=threading.Lock)
    stopping: threading.Event = field(default_factory=threading.Event)
    background: threading.Thread | None = None  # the warm-up and background builds
    loop: object = None  # the event loop serving the app (set at start-up)
    stop_deadline: float | None = None  # monotonic time by which stop() gives up

    def begin_shutdown(self, grace_s: float) -> None:
        """The first step of a stop (safe to call from a signal handler): background builds
        stop after the table they are on, the work pool admits nothing more, waiting jobs
        get 503 now and running ones 503 after ``grace_s`` unless they finish first."""
        self.stopping.set()
        loop = self.loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(self.pool.drain, grace_s)

    def stop(self, timeout: float) -> bool:
        """Stop every thread and process of this service, waiting at most ``timeout`` s.

        Returns
        -------
        bool
            True when the worker threads and the background thread have ended (the
            interpreter may then finalise); False when one still runs after ``timeout``.
        """
        import time

        if self.stop_deadline is None:  # a second call waits only what is left of the first
            self.stop_deadline = time.monotonic() + timeout
        deadline = self.stop_deadline
        self.stopping.set()
        stop_helper(self.readiness.helper,
                    timeout=max(0.1, min(timeout / 3, deadline - time.monotonic())))
        clean = self.pool.shutdown(timeout=max(0.0, deadline - time.monotonic()))
        if self.background is not None:
            self.background.join(max(0.0, deadline - time.monotonic()))
            clean = clean and not self.background.is_alive()
        return clean

    @property
    def allowed_resolutions(self) -> list[str]:
        return [f"{w}x{h}" for w, h in self.settings.resolutions]

    def resolution(self, value, field: str = "resolution") -> tuple[int, int] | None:
        """An allowed table size, or the default for None (422 naming ``field`` otherwise)."""
        if value is None:
            return self.settings.default_resolution
        size = tuple(int(v) for v in value)
        if size not in self.settings.resolutions:
            raise ApiError(422, f"{field}: {size[0]}x{size[1]} is not allowed; choose from "
                           f"{', '.join(self.allowed_resolutions)}")
        return size

    def query_resolution(self, text: str | None) -> tuple[int, int] | None:
        """:meth:`resolution` of a ``WxH`` query parameter."""
        if text is None:
            return self.settings.default_resolution
        try:  # the one WxH rule (brdfdiff.validation), the allowed sizes named on a mistake
            size = parse_resolution(text.strip(), "resolution")
        except InvalidInput:
            raise ApiError(422, f"resolution: expected WxH (one of "
                           f"{', '.join(self.allowed_resolutions)}), got {text!r}") from None
        return self.resolution(size)

    def surface_name(self, name: str, field: str) -> str:
        """``name`` if the store knows it (404 naming ``field`` otherwise)."""
        try:
            self.store.recipe(name)
        except NotFound as exc:
            raise ApiError(404, f"{field}: {exc}") from None
        return name

    async def run(self, fn, *args, **kwargs):
        """Run CPU work on the pool: :class:`~brdfdiff.errors.NotFound` -> 404,
        :class:`~brdfdiff.errors.InvalidInput` (BRDFError among them) -> 422.  Any other
        exception is a bug and propagates to the 500 handler (:mod:`brdfdiff.http.errors`)."""
        try:
            return await self.pool.run(fn, *args, **kwargs)
        except NotFound as exc:
            raise ApiError(404, str(exc)) from None
        except InvalidInput as exc:
            raise ApiError(422, str(exc)) from None


# The dependencies are ``async def`` although they never await: FastAPI runs a plain ``def``
# dependency on its thread pool, a hand-off per dependency and request (three on a compare,
# about 0.3 ms of one client's latency in all); these only read memory, so they run inline.


async def get_service(request: Request) -> ServiceState:
    """Dependency: the app's :class:`ServiceState`."""
    return request.app.state.service


Service = Annotated[ServiceState, Depends(get_service)]

_BEARER = HTTPBearer(auto_error=False, description="BRDFDIFF_TOKEN, when the server has one")


async def require_token(service: Service,
                        creds: Annotated[HTTPAuthorizationCredentials | None,
                                         Depends(_BEARER)]) -> None:
    """Dependency of POST routes: 401 unless the bearer token matches (when one is set)."""
    token = service.settings.token
    if not token:
        return
    if creds is None or not secrets.compare_digest(creds.credentials.encode(), token.encode()):
        raise ApiError(401, "missing or invalid bearer token (Authorization: Bearer ...)",
                       headers={"WWW-Authenticate": "Bearer"})


async def require_ready(service: Service) -> None:
    """Dependency of compare and render: 503 with Retry-After while the warm-up runs."""
    r = service.readiness
    if not r.ended:
        p = r.as_dict()
        raise ApiError(503, f"starting: warm-up {p['phase']} {p['done']}/{p['total']} "
                       f"({p['current']}); retry shortly", {"Retry-After": "5"})
