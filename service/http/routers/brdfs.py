"""BRDF store resource: ``POST /v1/brdfs`` (upload once), ``GET/HEAD /v1/brdfs/{id}``.

A measured file is stored content-addressed (its id is ``sha256:`` and the digest of the
decompressed file) in the data directory every process shares; compare, batch and render then
take ``{"id": "sha256:..."}`` wherever a BRDF goes.
"""

from __future__ import annotations

import io

from fastapi import APIRouter, Depends, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import JSONResponse, Response
from starlette.concurrency import run_in_threadpool

from brdfdiff.brdf import BRDFError
from brdfdiff.errors import InvalidInput

from ..bodies import _limited_stream, check_content_length, parse_multipart, read_upload
from ..deps import Service, require_token
from ..errors import ApiError, error_responses
from ..schemas import BrdfInfo
from ..storage import evicted_message, parse_brdf_id

__all__ = ["router"]

router = APIRouter(tags=["brdfs"])

_UPLOAD_DOC = {"requestBody": {"required": True, "content": {
    "application/octet-stream": {"schema": {"type": "string", "format": "binary"}},
    "multipart/form-data": {"schema": {"type": "object", "required": ["file"], "properties": {
        "file": {"type": "string", "format": "binary",
                 "description": "the measured file (optionally .gz)"}}}}}}}


async def _read_raw(request: Request, service, filename: str) -> tuple[str, bytes]:
    s = service.settings
    encoding = request.headers.get("content-encoding", "identity").strip().lower()
    if encoding not in ("identity", "gzip"):
        raise ApiError(415, f"body: Content-Encoding {encoding!r} not supported (gzip or none)")
    wire_cap = min(s.max_body_bytes, s.max_upload_bytes) if encoding == "identity" \
        else s.max_body_bytes
    chunks = []
    async for chunk in _limited_stream(request, wire_cap, f"file: {filename}"):
        chunks.append(chunk)
    data = b"".join(chunks)
    if encoding == "gzip" and not filename.lower().endswith(".gz"):
        filename += ".gz"  # inflated (capped) by read_upload like a .gz file
    return await service.pool.run(read_upload, "file", filename, io.BytesIO(data),
                                  s.max_upload_bytes)


@router.post("/v1/brdfs", response_model=BrdfInfo, status_code=201,
             responses={200: {"model": BrdfInfo, "description": "The server had it already"},
                        **error_responses(401, 413, 415, 422, 503)},
             openapi_extra=_UPLOAD_DOC, dependencies=[Depends(require_token)])
async def upload_brdf(
    request: Request, service: Service,
    filename: str | None = Query(None, description="file name of a raw body (its extension "
                                 "helps format detection; .gz means gzip); default "
                                 "upload.bin"),
):
    """Store a measured BRDF file once; returns its id, format and size.

    Send the file as the raw body (``application/octet-stream``, name in ``?filename=``) or as
    the multipart part ``file``.  gzip is accepted (a ``.gz`` name, the gzip magic, or
    ``Content-Encoding: gzip``); the decompressed file is capped by BRDFDIFF_MAX_UPLOAD_MB
    (413).  201 when stored, 200 when the server had it already.  Invalid or unrecognised
    files get 422 / 415 naming the file, and nothing is stored.
    """
    s = service.settings
    check_content_length(request, s)
    mime = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if mime == "multipart/form-data":
        form = await parse_multipart(
            request, _limited_stream(request, s.max_body_bytes, "upload"), s, 1, 1)
        try:
            part = form.get("file")
            if part is None or isinstance(part, str):
                raise ApiError(422, "file: form part required (the measured file)")
            name, data = await service.pool.run(read_upload, "file", part.filename or "upload",
                                                part.file, s.max_upload_bytes)
        finally:
            await form.close()
    else:
        name, data = await _read_raw(request, service, filename or "upload.bin")
    if not data:
        raise ApiError(422, f"file: {name}: empty file")

    try:
        desc, _, created = await service.pool.run(service.brdfs.put, data, name)
    except BRDFError as exc:
        status = 415 if "unrecognised BRDF format" in str(exc) else 422
        raise ApiError(status, f"file: {exc}") from None
    except InvalidInput as exc:  # over the store's disk budget
        raise ApiError(413, f"file: {exc}") from None
    return JSONResponse({**desc, "created": created}, status_code=201 if created else 200,
                        headers={"Location": f"/v1/brdfs/{desc['id']}"})


def _hex(brdf_id: str) -> str:
    hexdigest = parse_brdf_id(brdf_id)
    if hexdigest is None:
        raise ApiError(422, f"id: expected 'sha256:' and 64 lowercase hex digits, got "
                       f"{brdf_id!r}")
    return hexdigest


_ID = PathParam(..., description="sha256:<64 hex digits>, as POST /v1/brdfs returned it")


@router.get("/v1/brdfs/{brdf_id}", response_model=BrdfInfo,
            responses=error_responses(404, 422))
async def describe_brdf(service: Service, brdf_id: str = _ID):
    """The stored BRDF's description (404 "upload it again" when evicted or unknown)."""
    desc = await run_in_threadpool(service.brdfs.describe, _hex(brdf_id))  # off the loop
    if desc is None:
        raise ApiError(404, evicted_message(brdf_id))
    return JSONResponse(desc)


@router.head("/v1/brdfs/{brdf_id}", response_class=Response,
             responses={200: {"description": "The server has it"},
                        404: {"description": "Unknown or evicted: upload it again"}})
async def has_brdf(service: Service, brdf_id: str = _ID):
    """Whether the server has the BRDF (200) or not (404), without a body."""
    if parse_brdf_id(brdf_id) is None or not await run_in_threadpool(
            service.brdfs.has, parse_brdf_id(brdf_id)):
        return Response(status_code=404)
    return Response(status_code=200)
