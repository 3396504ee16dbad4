"""Errors of the HTTP layer: every client mistake is ``{"detail": "..."}`` with a 4xx.

:class:`ApiError` is raised by routes and dependencies; :func:`install_handlers` maps it,
validation errors, a full work pool (503 with ``Retry-After``), a client that went away and
any unexpected exception (logged, 500 without a traceback) onto JSON responses.
"""

from __future__ import annotations

import json
import logging
import uuid

from fastapi import FastAPI
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.requests import ClientDisconnect

from brdfdiff.errors import InvalidInput, NotFound, Unavailable

from .runtime import Saturated
from .schemas import ErrorBody

__all__ = ["ApiError", "error_responses", "format_validation", "loads_json",
           "install_handlers"]

log = logging.getLogger("brdfdiff.http")

#: Deepest nesting of JSON a request may hold (objects and arrays); a material spec needs 4.
MAX_JSON_DEPTH = 32


class ApiError(Exception):
    """An error answered as ``{"detail": ...}`` with ``status``."""

    def __init__(self, status: int, detail: str, headers: dict | None = None):
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.headers = headers


#: FastAPI's detail for a body it cannot decode before validation (fastapi.routing).
_FASTAPI_BODY_ERROR = "There was an error parsing the body"


def error_responses(*codes: int) -> dict:
    """OpenAPI ``responses`` entries for the given error status codes."""
    text = {304: "Not modified", 401: "Missing or invalid bearer token",
            404: "Unknown surface, result or image", 413: "Request body over the upload cap",
            415: "Unsupported media type or unrecognised BRDF format",
            422: "Invalid request: detail names the field or file",
            503: "Server busy or starting (see Retry-After)"}
    return {c: ({"description": text[c]} if c == 304 else
                {"model": ErrorBody, "description": text[c]}) for c in codes}


def format_validation(errors) -> str:
    """One line naming each invalid field of a pydantic/FastAPI validation error."""
    parts = []
    for e in errors:
        loc = [str(p) for p in e.get("loc", ()) if p not in ("body",)]
        where = ".".join(loc) or "body"
        parts.append(f"{where}: {e.get('msg', 'invalid')}")
    return "; ".join(parts) or "invalid request"


def _reject_constant(name: str):
    raise InvalidInput(f"{name} is not valid JSON (NaN and Infinity are not allowed)")


def _json_depth(raw: str, limit: int) -> int:
    """Deepest bracket nesting of JSON text (outside strings), stopping past ``limit``."""
    depth = deepest = 0
    in_string = escape = False
    for ch in raw:
        if in_string:
            if escape:
                escape = False
            elif ch == "\\":
                escape = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > limit:
                    return deepest
        elif ch in "]}":
            depth -= 1
    return deepest


def loads_json(raw: bytes | str, what: str):
    """Parse strict JSON (no NaN/Infinity, at most :data:`MAX_JSON_DEPTH` levels deep) or
    raise a 422 :class:`ApiError` naming ``what``."""
    try:
        text = raw.decode() if isinstance(raw, bytes) else raw
    except UnicodeDecodeError:
        raise ApiError(422, f"{what}: not UTF-8 text") from None
    if _json_depth(text, MAX_JSON_DEPTH) > MAX_JSON_DEPTH:
        raise ApiError(422, f"{what}: JSON nested deeper than {MAX_JSON_DEPTH} levels")
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise ApiError(422, f"{what}: invalid JSON at line {exc.lineno} column {exc.colno}: "
                       f"{exc.msg}") from None
    except ValueError as exc:
        raise ApiError(422, f"{what}: {exc}") from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise ApiError(422, f"{what}: JSON nested too deeply") from None


def install_handlers(app: FastAPI) -> None:
    """Answer every error as JSON ``{"detail": ...}`` (no traceback ever reaches a client)."""

    @app.exception_handler(ApiError)
    async def _api_error(_request, exc: ApiError):
        return JSONResponse({"detail": exc.detail}, status_code=exc.status, headers=exc.headers)

    # the taxonomy of brdfdiff.errors, raised outside ServiceState.run (request checks)
    @app.exception_handler(InvalidInput)
    async def _invalid(_request, exc: InvalidInput):
        return JSONResponse({"detail": str(exc)}, status_code=422)

    @app.exception_handler(NotFound)
    async def _not_found(_request, exc: NotFound):
        return JSONResponse({"detail": str(exc)}, status_code=404)

    @app.exception_handler(Unavailable)
    async def _unavailable(_request, exc: Unavailable):
        return JSONResponse({"detail": str(exc)}, status_code=503,
                            headers={"Retry-After": str(exc.retry_after)})

    @app.exception_handler(Saturated)
    async def _saturated(_request, exc: Saturated):
        return JSONResponse({"detail": str(exc)}, status_code=503,
                            headers={"Retry-After": str(exc.retry_after)})

    @app.exception_handler(RequestValidationError)
    async def _validation(_request, exc: RequestValidationError):
        return JSONResponse({"detail": format_validation(exc.errors())}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(_request, exc: StarletteHTTPException):
        if exc.status_code == 400 and exc.detail == _FASTAPI_BODY_ERROR:
            # a JSON body FastAPI cannot even decode (not UTF-8): the 422 of every bad body,
            # in the words POST /v1/compare gives
            return JSONResponse({"detail": "body: not UTF-8 text"}, status_code=422)
        return JSONResponse({"detail": str(exc.detail)}, status_code=exc.status_code,
                            headers=getattr(exc, "headers", None))

    @app.exception_handler(ClientDisconnect)
    async def _gone(_request, _exc):
        return Response(status_code=400)

    @app.exception_handler(Exception)
    async def _internal(request, exc: Exception):
        # a bug, never bad input: the client gets an id to quote, the log the traceback
        request_id = uuid.uuid4().hex[:16]
        log.error("internal error %s on %s %s", request_id, request.method, request.url.path,
                  exc_info=exc)
        return JSONResponse({"detail": f"internal server error (request id {request_id})",
                             "request_id": request_id}, status_code=500,
                            headers={"X-Request-Id": request_id})
