"""Tables resource: ``GET /v1/surfaces`` and ``GET/HEAD /v1/tables/{name}``."""

from __future__ import annotations

import logging
import threading

from fastapi import APIRouter, Query, Request
from fastapi.responses import FileResponse, Response
from starlette.concurrency import run_in_threadpool

from brdfdiff.errors import BuildStopped

from .. import encode
from ..deps import Service
from ..errors import error_responses
from ..schemas import SurfaceInfo

__all__ = ["router"]

router = APIRouter(tags=["tables"])
log = logging.getLogger("brdfdiff.http")


def _root(request: Request) -> str:
    return request.scope.get("root_path", "").rstrip("/")


@router.get("/v1/surfaces", response_model=list[SurfaceInfo], responses=error_responses(503))
async def surfaces(request: Request, service: Service):
    """Every direction table with its state; size, 4D coverage, dark fraction and surface
    parameters of those that are ready.

    Answers at once, also during the start-up warm-up: a table being built is listed as
    ``"building"`` and one not built yet as ``"pending"`` (their figures are null), never
    waited for.  When no warm-up or background build is running, the pending tables are
    then built one after another in the background (about 0.5 s each at 640x480; a stack
    takes one build per view), so a later listing shows them ready.
    """
    size = service.settings.default_resolution
    items = await run_in_threadpool(_listing, service, _root(request), size)
    pending = [item["name"] for item in items if item["state"] == "pending"]
    if pending:
        _build_in_background(service, pending, size)
    return items


def _listing(service, root: str, size) -> list[dict]:
    """The items of ``GET /v1/surfaces`` (on a thread: a table on disk is read once)."""
    store = service.store
    out = []
    for name in store.names():
        state, table = store.peek(name, size)
        recipe = store.recipe(name)
        item = {"name": name, "state": state,
                "description": getattr(recipe, "description", "") or "",
                "surface": name, "resolution": list(size or store.default_size(name)),
                "parameters": {}, "table_url": f"{root}/v1/tables/{name}"}
        if table is not None:
            a = table.attrs
            item.update({
                "surface": str(a.get("surface", name)),
                "resolution": [table.width, table.height],
                "coverage_4d": float(a["coverage_4d"]),
                "coverage_iso": float(a["coverage_iso"]),
                "dark_fraction": float(a["dark_fraction"]),
                "parameters": a.get("surface_params") or {},
                "scene": a.get("scene"), "content_digest": table.digest,
            })
        out.append(item)
    return out


def _build_in_background(service, names: list[str], size) -> None:
    """Build ``names`` one after another in the service's background thread, unless that
    thread runs already (the warm-up and its background builds get to them) or the service
    is stopping.  Called on the event loop only, so two listings never start two builders."""
    running = service.background
    if (running is not None and running.is_alive()) or service.stopping.is_set():
        return
    ready = service.readiness

    def build():
        ready.update(background="building", background_left=len(names))
        try:
            for k, name in enumerate(names):
                if service.stopping.is_set():
                    raise BuildStopped("background builds stopped")
                service.store.get(name, size, stop=service.stopping)
                ready.update(background_left=len(names) - k - 1)
            ready.update(background="done")
        except BuildStopped:
            ready.update(background="stopped")
        except Exception:  # noqa: BLE001 - a request for that table reports its error
            log.exception("background build of the listed tables failed")
            ready.update(background="failed")

    service.background = threading.Thread(target=build, name="brdfdiff-listed-builds",
                                          daemon=True)
    service.background.start()


async def table_file(
    request: Request, name: str, service: Service,
    format: str = Query("hdf5", pattern="^(hdf5|csv)$",
                        description="hdf5: the table file; csv: x,y,mask,theta_i,phi_i,"
                        "theta_v,phi_v (degrees) of every surface pixel"),
    resolution: str | None = Query(None, description="WxH, one of the allowed sizes"),
):
    """Download a direction table (ETag = content digest; If-None-Match gives 304)."""
    service.surface_name(name, "name")
    size = service.query_resolution(resolution)
    table = await service.run(service.store.get, name, size)
    etag = f'"{table.digest}"' if format == "hdf5" else f'"{table.digest}-csv"'
    headers = {"ETag": etag, "Cache-Control": "no-cache"}
    inm = request.headers.get("if-none-match")
    if inm:
        tags = {t.strip().removeprefix("W/") for t in inm.split(",")}
        if "*" in tags or etag in tags:
            return Response(status_code=304, headers=headers)
    w, h = table.width, table.height
    if format == "hdf5":
        return FileResponse(table.path, media_type="application/x-hdf5", headers=headers,
                            filename=f"{name}_{w}x{h}.h5")
    with service.csv_lock:
        data = service.csv_cache.get(etag)
    if data is None:
        data = await service.pool.run(encode.directions_csv, table)
        with service.csv_lock:
            if len(service.csv_cache) > 16:
                service.csv_cache.clear()
            service.csv_cache[etag] = data
    headers["Content-Disposition"] = f'attachment; filename="{name}_{w}x{h}.csv"'
    if request.method == "HEAD":
        headers["Content-Length"] = str(len(data))
        return Response(b"", media_type="text/csv", headers=headers)
    return Response(data, media_type="text/csv", headers=headers)


for _method in ("GET", "HEAD"):
    router.add_api_route(
        "/v1/tables/{name}", table_file, methods=[_method],
        operation_id=f"{_method.lower()}_table", response_class=Response, responses={
            200: {"description": "The HDF5 table (tables/FORMAT.md) or the CSV direction "
                  "list", "content": {"application/x-hdf5": {}, "text/csv": {}}},
            **error_responses(304, 404, 422, 503)})
