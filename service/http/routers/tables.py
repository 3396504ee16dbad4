"""Tables resource: ``GET /v1/surfaces`` and ``GET/HEAD /v1/tables/{name}``."""

from __future__ import annotations

from fastapi import APIRouter, Query, Request
from fastapi.responses import FileResponse, Response

from .. import encode
from ..deps import Service
from ..errors import error_responses
from ..schemas import SurfaceInfo

__all__ = ["router"]

router = APIRouter(tags=["tables"])


def _root(request: Request) -> str:
    return request.scope.get("root_path", "").rstrip("/")


@router.get("/v1/surfaces", response_model=list[SurfaceInfo], responses=error_responses(503))
async def surfaces(request: Request, service: Service):
    """Every direction table: size, 4D coverage, dark fraction and surface parameters.

    A missing table is built on first use (about 0.5 s at 640x480).
    """
    store = service.store
    out = []
    for name in store.names():
        table = await service.run(store.get, name, service.settings.default_resolution)
        recipe = store.recipe(name)
        a = table.attrs
        out.append({
            "name": name, "description": getattr(recipe, "description", "") or "",
            "surface": str(a.get("surface", name)),
            "resolution": [table.width, table.height],
            "coverage_4d": float(a["coverage_4d"]),
            "coverage_iso": float(a["coverage_iso"]),
            "dark_fraction": float(a["dark_fraction"]),
            "parameters": a.get("surface_params") or {},
            "scene": a.get("scene"), "content_digest": table.digest,
            "table_url": f"{_root(request)}/v1/tables/{name}",
        })
    return out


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
