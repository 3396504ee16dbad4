"""Service resource: ``GET /v1/health`` and the web viewer at ``/``."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, JSONResponse

from brdfdiff.engine import version

from ..deps import Service
from ..schemas import Health

__all__ = ["router", "WEB_DIR"]

WEB_DIR = Path(__file__).resolve().parents[2] / "web"

router = APIRouter(tags=["service"])


@router.get("/", include_in_schema=False)
async def index():
    return FileResponse(WEB_DIR / "index.html", media_type="text/html")


@router.get("/v1/health", response_model=Health,
            responses={503: {"model": Health, "description": "starting: the warm-up runs"}})
async def health(service: Service):
    """Service status, the tables on disk, allowed resolutions and the pool load.

    200 ``"status": "ok"`` once the service is ready; 503 ``"status": "starting"`` while the
    start-up warm-up builds tables and compiles kernels (``warmup`` gives its phase, steps
    done and total, and the elapsed seconds).
    """
    s, store, ready = service.settings, service.store, service.readiness
    names = store.names()
    on_disk = [n for n in names if store.path(n, s.default_resolution).is_file()]
    doc = {
        "status": "ok" if ready.ended else "starting", "version": version(),
        "warmup": ready.as_dict(),
        "tables": {"available": names, "loaded": on_disk, "count": len(on_disk),
                   "directory": str(store.directory)},
        "resolutions": [list(r) for r in s.resolutions],
        "default_resolution": list(s.default_resolution) if s.default_resolution else None,
        "workers": s.workers, "jobs_in_flight": service.pool.pending,
        "results_kept": len(service.results),
    }
    if not ready.ended:
        return JSONResponse(doc, status_code=503, headers={"Retry-After": "5"})
    return doc
