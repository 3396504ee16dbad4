"""Render resource: ``POST /v1/render``, one BRDF on one surface as PNG or EXR."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request
from fastapi.responses import Response

from brdfdiff.display import DisplaySettings, to_display
from brdfdiff.engine import render as engine_render

from .. import encode
from ..bodies import body_doc, load_brdf_part, parse_options, read_body
from ..deps import Service, require_ready, require_token
from ..errors import error_responses
from ..schemas import RenderBody, RenderOptions

__all__ = ["router"]

router = APIRouter(tags=["compare"])


@router.post("/v1/render", response_class=Response,
             responses={200: {"description": "The render", "content": {
                 "image/png": {}, "image/x-exr": {}}},
                 **error_responses(401, 404, 413, 415, 422, 503)},
             openapi_extra=body_doc(RenderBody, {
                 "brdf": "the BRDF: a measured file or a JSON spec"}),
             dependencies=[Depends(require_token), Depends(require_ready)])
async def render(request: Request, service: Service):
    """Shade one BRDF on one surface: PNG preview or linear EXR (``format``).

    ``brdf`` is a JSON spec, ``{"id": "sha256:..."}`` of a BRDF uploaded with
    ``POST /v1/brdfs`` (404 "upload it again" once evicted), or a multipart file part.
    """
    raw_options, raw = await read_body(request, service, ("brdf",))
    opts = parse_options(RenderOptions, raw_options)
    service.surface_name(opts.surface, "surface")
    size = service.resolution(opts.resolution)
    brdf, _ = await load_brdf_part(service, "brdf", raw["brdf"])

    def work():
        image, st = engine_render(brdf, opts.surface, size, store=service.store)
        if opts.format == "exr":
            return encode.exr_bytes(image)
        disp, _, _ = to_display(image, image, st.lit_mask, DisplaySettings())
        return encode.png_bytes(disp)

    data = await service.run(work)
    media = "image/png" if opts.format == "png" else "image/x-exr"
    return Response(data, media_type=media, headers={
        "Content-Disposition": f'inline; filename="{opts.surface}.{opts.format}"'})
