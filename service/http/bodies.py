"""Request bodies of the POST routes: JSON or multipart (files and JSON parts), capped.

A BRDF part is a JSON material spec, ``{"id": "sha256:..."}`` (a BRDF uploaded with
``POST /v1/brdfs``) or an uploaded measured file; the other fields are the route's options (a
pydantic model).  Every failure is an :class:`ApiError` naming the part.

Limits: the whole body as sent is capped by ``Settings.max_body_bytes``; each uploaded file by
``Settings.max_upload_bytes`` after gzip decompression (a part whose name ends in ``.gz`` or
whose content starts with the gzip magic, or a body sent with ``Content-Encoding: gzip``).
Decompression streams in 1 MiB steps and stops as soon as the cap is crossed (413), so a gzip
bomb costs at most the cap in memory and the time to inflate it.
"""

from __future__ import annotations

import zlib

from fastapi import Request
from pydantic import ValidationError
from starlette.formparsers import FormParser, MultiPartException, MultiPartParser

from brdfdiff.brdf import BRDFError, parse_material
from brdfdiff.errors import InvalidInput
from brdfdiff.http.storage import evicted_message, parse_brdf_id

from .deps import ServiceState
from .errors import ApiError, format_validation, loads_json

__all__ = ["read_body", "parse_options", "load_brdf_part", "body_doc", "gunzip_capped",
           "resolve_brdf", "read_upload"]

_UNRECOGNISED = "unrecognised BRDF format"
GZIP_MAGIC = b"\x1f\x8b"
_STEP = 1 << 20


def _over(what: str, cap: int) -> ApiError:
    return ApiError(413, f"{what}: decompressed size over the {cap}-byte cap "
                    "(BRDFDIFF_MAX_UPLOAD_MB)")


def gunzip_capped(read, cap: int, what: str) -> bytes:
    """Inflate a gzip stream read by ``read(n)``, refusing (413) past ``cap`` output bytes.

    Memory stays below ``cap`` plus two 1 MiB steps whatever the compression ratio.
    """
    d = zlib.decompressobj(wbits=31)
    out = bytearray()
    try:
        while not d.eof:
            chunk = read(_STEP)
            if not chunk:
                raise ApiError(422, f"{what}: truncated gzip stream")
            while chunk:
                piece = d.decompress(chunk, _STEP)
                out += piece
                if len(out) > cap:
                    raise _over(what, cap)
                chunk = d.unconsumed_tail
        out += d.flush()
    except zlib.error as exc:
        raise ApiError(422, f"{what}: invalid gzip data ({exc})") from None
    if len(out) > cap:
        raise _over(what, cap)
    return bytes(out)


async def _gunzip_stream(chunks, cap: int, what: str):
    """Inflate an async stream of gzip chunks (``Content-Encoding: gzip``), capped."""
    d = zlib.decompressobj(wbits=31)
    total = 0
    try:
        async for chunk in chunks:
            while chunk and not d.eof:
                piece = d.decompress(chunk, _STEP)
                total += len(piece)
                if total > cap:
                    raise ApiError(413, f"{what}: decompressed body over the {cap}-byte cap")
                if piece:
                    yield piece
                chunk = d.unconsumed_tail
    except zlib.error as exc:
        raise ApiError(422, f"{what}: invalid gzip data ({exc})") from None
    if not d.eof:
        raise ApiError(422, f"{what}: truncated gzip stream")


def _part_schema(doc: str) -> dict:
    return {"description": doc, "oneOf": [{"type": "string", "format": "binary"},
                                          {"type": "string"}]}


def body_doc(model, parts: dict[str, str]) -> dict:
    """``openapi_extra`` describing a JSON body (``model``) or a multipart form."""
    props = {name: _part_schema(doc) for name, doc in parts.items()}
    props["options"] = {"type": "string",
                        "description": "JSON object with the remaining fields of the JSON body"}
    return {"requestBody": {"required": True, "content": {
        "application/json": {"schema": model.model_json_schema()},
        "multipart/form-data": {"schema": {"type": "object", "properties": props,
                                           "required": list(parts)}},
    }}}


async def _limited_stream(request: Request, cap: int, what: str):
    total = 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > cap:
            raise ApiError(413, f"{what}: request body over {cap} bytes")
        yield chunk


class CappedMultiPartParser(MultiPartParser):
    """starlette's multipart parser with a cap on each file part as it streams in (413 naming
    the part and file as soon as one crosses ``file_cap`` bytes, the rest unread)."""

    def __init__(self, *args, file_cap: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.file_cap = file_cap
        self._part_bytes = 0

    def on_part_begin(self) -> None:
        super().on_part_begin()
        self._part_bytes = 0

    def on_part_data(self, data: bytes, start: int, end: int) -> None:
        part = self._current_part
        if part.file is not None:
            self._part_bytes += end - start
            if self._part_bytes > self.file_cap:
                raise ApiError(413, f"{part.field_name}: {part.file.filename}: upload over "
                               f"{self.file_cap} bytes (the per-file cap, "
                               "BRDFDIFF_MAX_UPLOAD_MB)")
        super().on_part_data(data, start, end)


async def _form_fields(form, brdf_parts):
    known = set(brdf_parts) | {"options"}
    for key in form.keys():
        if key not in known:
            raise ApiError(422, f"{key}: unknown form part (expected "
                           f"{', '.join(sorted(known))})")
    options: dict = {}
    raw = form.get("options")
    if raw is not None:
        if not isinstance(raw, str):
            raise ApiError(422, "options: expected a JSON text part, got a file")
        options = loads_json(raw, "options")
        if not isinstance(options, dict):
            raise ApiError(422, "options: expected a JSON object")
    brdfs = {}
    for part in brdf_parts:
        value = form.get(part)
        if value is None:
            value = options.pop(part, None)
            if value is None:
                raise ApiError(422, f"{part}: form part required (a file or a JSON spec)")
        elif isinstance(value, str):
            value = loads_json(value, part)
        else:
            value = (value.filename or part, value)  # read (and inflated) on the pool
        brdfs[part] = value
    return options, brdfs


def check_content_length(request: Request, settings) -> None:
    """413 before reading when ``Content-Length`` is over the whole-body cap."""
    length = request.headers.get("content-length")
    cap = settings.max_body_bytes
    if length and length.isdigit() and int(length) > cap:
        raise ApiError(413, f"body: Content-Length {length} over the {cap}-byte cap "
                       "(BRDFDIFF_MAX_BODY_MB)")


async def parse_multipart(request: Request, chunks, settings, max_files: int,
                          max_fields: int):
    """The form of a multipart body streamed from ``chunks``, each file capped by
    BRDFDIFF_MAX_UPLOAD_MB (422 for a malformed body); close it when done."""
    parser = CappedMultiPartParser(request.headers, chunks, max_files=max_files,
                                   max_fields=max_fields,
                                   max_part_size=settings.max_json_bytes,
                                   file_cap=settings.max_upload_bytes)
    try:
        return await parser.parse()
    except MultiPartException as exc:
        raise ApiError(422, f"multipart body: {exc.message}") from None


async def read_body(request: Request, service: ServiceState, brdf_parts: tuple[str, ...]):
    """``(options dict, {part: spec dict | (filename, bytes)})`` of a JSON or form body."""
    settings = service.settings
    mime = request.headers.get("content-type", "").split(";")[0].strip().lower()
    check_content_length(request, settings)
    cap = settings.max_body_bytes
    encoding = request.headers.get("content-encoding", "identity").strip().lower()
    if encoding not in ("identity", "gzip"):
        raise ApiError(415, f"body: Content-Encoding {encoding!r} not supported (gzip or none)")

    def stream(wire_cap, decoded_cap, what):
        chunks = _limited_stream(request, wire_cap, what)
        return _gunzip_stream(chunks, decoded_cap, what) if encoding == "gzip" else chunks

    if mime == "application/json" or mime.endswith("+json"):
        jcap = min(cap, settings.max_json_bytes)
        parts = []
        async for chunk in stream(jcap, jcap, "JSON body"):
            parts.append(chunk)
        body = loads_json(b"".join(parts), "body")
        if not isinstance(body, dict):
            raise ApiError(422, f"body: expected a JSON object, got {type(body).__name__}")
        brdfs = {}
        for part in brdf_parts:
            if part not in body:
                raise ApiError(422, f"{part}: field required")
            brdfs[part] = body.pop(part)
        return body, brdfs
    if mime == "multipart/form-data":
        form = await parse_multipart(request, stream(cap, cap, "upload"), settings,
                                     len(brdf_parts), len(brdf_parts) + 1)
        try:
            options, brdfs = await _form_fields(form, brdf_parts)
            for part, value in brdfs.items():
                if isinstance(value, tuple):
                    brdfs[part] = await service.pool.run(read_upload, part, value[0],
                                                         value[1].file,
                                                         settings.max_upload_bytes)
            return options, brdfs
        finally:
            await form.close()
    if mime == "application/x-www-form-urlencoded":
        form = await FormParser(request.headers,
                                stream(settings.max_json_bytes, settings.max_json_bytes,
                                       "form body")).parse()
        return await _form_fields(form, brdf_parts)
    raise ApiError(415, f"body: content type {mime or 'missing'!r} not supported; send "
                   "application/json or multipart/form-data")


def parse_options(model, data: dict):
    """Validate the options against their pydantic ``model`` (422 naming the fields)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ApiError(422, format_validation(exc.errors())) from None


def read_upload(part: str, filename: str, fileobj, cap: int) -> tuple[str, bytes]:
    """``(name, bytes)`` of an uploaded file part, inflated when gzip, at most ``cap`` bytes
    (413 naming the part and file beyond).  ``name`` loses a ``.gz`` suffix."""
    fileobj.seek(0)
    head = fileobj.read(2)
    fileobj.seek(0)
    what = f"{part}: {filename}"
    if head == GZIP_MAGIC or filename.lower().endswith(".gz"):
        data = gunzip_capped(fileobj.read, cap, what)
        name = filename[:-3] if filename.lower().endswith(".gz") else filename
        return name, data
    data = fileobj.read(cap + 1)
    if len(data) > cap:
        raise ApiError(413, f"{what}: file over the {cap}-byte cap (BRDFDIFF_MAX_UPLOAD_MB)")
    return filename, data


def resolve_brdf(service: ServiceState, part: str, value):
    """``(brdf, recipe entry)`` of a BRDF value (runs on a worker thread).

    ``value`` is a spec dict, ``{"id": "sha256:..."}`` or ``(filename, bytes)`` of an upload
    (kept in the BRDF store, so the recipe names it by id and any process can recompute).
    """
    try:
        if isinstance(value, tuple):
            filename, data = value
            if not data:
                raise ApiError(422, f"{part}: {filename}: empty file")
            desc, brdf, _ = service.brdfs.put(data, filename)
            return brdf, {"id": desc.get("id", f"sha256:{brdf.sha256}")}
        if not isinstance(value, dict):
            raise ApiError(422, f"{part}: expected a material spec object or "
                           f"{{\"id\": \"sha256:...\"}}, got {type(value).__name__}")
        if "id" in value:
            extra = set(value) - {"id"}
            if extra:
                raise ApiError(422, f"{part}: an id reference takes no other field (got "
                               f"{', '.join(sorted(extra))})")
            hexdigest = parse_brdf_id(value["id"])
            if hexdigest is None:
                raise ApiError(422, f"{part}.id: expected 'sha256:' and 64 lowercase hex "
                               f"digits, got {value['id']!r}")
            brdf = service.brdfs.get(hexdigest)
            if brdf is None:
                raise ApiError(404, f"{part}: {evicted_message(value['id'])}")
            return brdf, {"id": value["id"]}
        return parse_material(value), value
    except BRDFError as exc:
        status = 415 if _UNRECOGNISED in str(exc) else 422
        raise ApiError(status, f"{part}: {exc}") from None
    except InvalidInput as exc:  # over the store's disk budget
        raise ApiError(413, f"{part}: {exc}") from None


async def load_brdf_part(service: ServiceState, part: str, value):
    """The BRDF of a body part (see :func:`resolve_brdf`): ``(brdf, recipe entry)``."""
    if isinstance(value, dict) and "id" not in value:
        return resolve_brdf(service, part, value)  # an analytic spec: no thread hand-off
    return await service.pool.run(resolve_brdf, service, part, value)

