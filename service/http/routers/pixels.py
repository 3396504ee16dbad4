"""Viewer data: the per-pixel arrays behind the web viewer's readout, as compact binary.

The viewer at ``/`` answers a pointer move from arrays it holds, with no request per move.
It fetches them once per table view and once per result view:

* ``GET /v1/tables/{name}/pixels`` - the table's own ``theta_i``, ``phi_i``, ``theta_v``,
  ``phi_v`` (float32, radians, as stored; NaN off the surface), ``mask`` (uint8) and
  ``light_distance`` (float32, metres: the distance d from the point to the light) of one
  view; with them the viewer divides a radiance by the light factor ``cos(theta_i) I / d^2``
  (``I`` = the result's ``light_intensity``) to read f_r in 1/sr;
* ``GET /v1/results/{id}/pixels`` - the reference and test linear RGB renders (float32,
  (H, W, 3)), ``delta_e2000`` (float32, (H, W)) and every other map the result computed, of
  one view; the header's ``light_intensity`` is the point light's radiant intensity I in W/sr
  (1, as :func:`brdfdiff.shading.shade` renders: radiance = f_r cos(theta_i) I / d^2);
* ``GET /v1/results/{id}/cells`` - the blind-spot report's cells (``difference`` D_c as
  float32, ``seen`` as uint8, in the C order of the report's cell array) with the geometry of
  the blind-spot picture (:func:`brdfdiff.blindspot.blindspot_image`: which axes run along its
  rows and columns, and the cell edges in degrees).

Every body is one *array pack* (:data:`PACK_MEDIA_TYPE`)::

    uint32 little-endian  n, the length of the header
    n bytes               the header: UTF-8 JSON, padded with spaces so that 4 + n is a
                          multiple of 8
    ...                   the arrays, C order, little-endian, each starting at a multiple of 8
                          bytes from the end of the header

The header holds ``format`` (``"brdfdiff-array-pack"``), ``version`` (1), ``byte_order``
(``"little"``), ``arrays``: ``[{"name", "dtype" ("float32" | "uint8"), "shape", "offset",
"nbytes"}]`` (``offset`` from the end of the header), and fields describing the content.
A browser reads it with one ``DataView`` and typed-array views, no copy.
"""

from __future__ import annotations

import json

import numpy as np
from fastapi import APIRouter, Query, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from brdfdiff.blindspot.domain import _cell_edges
from brdfdiff.metrics import MAPS, color
from brdfdiff.precompute.coverage import N_ISO_BINS

from ..deps import Service
from ..errors import ApiError, error_responses
from . import compare as compare_routes

__all__ = ["router", "PACK_MEDIA_TYPE", "pack_arrays", "unpack_arrays"]

router = APIRouter(tags=["viewer"])

#: Media type of an array pack (the module docstring gives its layout).
PACK_MEDIA_TYPE = "application/octet-stream"
PACK_FORMAT = "brdfdiff-array-pack"
_DTYPES = {"float32": np.dtype("<f4"), "uint8": np.dtype("u1")}
#: Layout of the table pack, part of its ETag (p2: with ``light_distance``), so that a browser
#: holding an older pack fetches the new one.
_TABLE_PACK_LAYOUT = "p2"
#: Radiant intensity of the point light of every render (W/sr): brdfdiff.shading.shade's
#: default, which the engine uses.
LIGHT_INTENSITY = 1.0
#: Views of a stack the query accepts (the shipped stacks have up to 8).
MAX_VIEW = 63


def _pad8(n: int) -> int:
    return (-n) % 8


def pack_arrays(meta: dict, arrays: list[tuple[str, np.ndarray]]) -> bytes:
    """One array pack: ``meta`` (JSON-able fields of the header) and the named arrays
    (float32 or uint8; converted to little-endian, C order)."""
    entries, blobs, offset = [], [], 0
    for name, arr in arrays:
        dtype = "uint8" if arr.dtype == np.uint8 else "float32"
        data = np.ascontiguousarray(arr, dtype=_DTYPES[dtype]).tobytes()
        entries.append({"name": name, "dtype": dtype, "shape": list(arr.shape),
                        "offset": offset, "nbytes": len(data)})
        blobs.append(data)
        pad = _pad8(len(data))
        if pad:
            blobs.append(b"\0" * pad)
        offset += len(data) + pad
    header = {"format": PACK_FORMAT, "version": 1, "byte_order": "little", **meta,
              "arrays": entries}
    text = json.dumps(header, separators=(",", ":"), allow_nan=False).encode()
    text += b" " * _pad8(4 + len(text))
    return b"".join([np.uint32(len(text)).astype("<u4").tobytes(), text, *blobs])


def unpack_arrays(data: bytes) -> tuple[dict, dict[str, np.ndarray]]:
    """The header and the arrays of an array pack (the inverse of :func:`pack_arrays`)."""
    n = int(np.frombuffer(data[:4], "<u4")[0])
    header = json.loads(data[4:4 + n])
    base = 4 + n
    out = {}
    for a in header["arrays"]:
        start = base + a["offset"]
        out[a["name"]] = np.frombuffer(data[start:start + a["nbytes"]],
                                       _DTYPES[a["dtype"]]).reshape(a["shape"])
    return header, out


def _pack_response(data: bytes, headers: dict) -> Response:
    return Response(data, media_type=PACK_MEDIA_TYPE, headers=headers)


_PACK_RESPONSES = {
    200: {"description": "An array pack (module brdfdiff.http.routers.pixels): uint32 LE "
          "header length, JSON header, then little-endian C-order arrays",
          "content": {PACK_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}}}},
}


def _check_view(view: int, views: int) -> int:
    if view >= views:
        raise ApiError(422, f"view: {view} is out of range; this table has {views} "
                       f"view{'s' if views != 1 else ''} (0..{views - 1})")
    return view


# ---------------------------------------------------------------------------- tables
def _table_pack(table, name: str, view: int) -> bytes:
    views = getattr(table, "views", None) or [table]
    v = views[_check_view(view, len(views))]
    d = v.data
    meta = {"kind": "table", "name": name, "width": v.width, "height": v.height,
            "view": view, "views": len(views), "content_digest": table.digest,
            "view_digest": v.digest, "angle_unit": "rad",
            "mask_values": {"0": "background", "1": "lit", "2": "shadowed",
                            "3": "facing away from the light"},
            "light_distance_unit": "m"}
    return pack_arrays(meta, [(k, d[k]) for k in ("theta_i", "phi_i", "theta_v", "phi_v")]
                       + [("mask", d["mask"].astype(np.uint8, copy=False)),
                          ("light_distance", d["light_distance"])])


@router.get("/v1/tables/{name}/pixels", response_class=Response,
            responses={**_PACK_RESPONSES, **error_responses(304, 404, 422, 503)})
async def table_pixels(
    request: Request, name: str, service: Service,
    resolution: str | None = Query(None, description="WxH, one of the allowed sizes"),
    view: int = Query(0, ge=0, le=MAX_VIEW, description="view of a stack (0 for a table)"),
):
    """The direction arrays of one view of a table, for the viewer's readout.

    ``theta_i``, ``phi_i``, ``theta_v``, ``phi_v`` (float32 (H, W), radians, NaN where the
    ray misses), ``mask`` (uint8 (H, W)) and ``light_distance`` (float32 (H, W), metres, the
    d of the light factor cos(theta_i) I / d^2) exactly as the table stores them.  ETag = the
    table's content digest, the view and the pack's layout (If-None-Match gives 304).
    """
    service.surface_name(name, "name")
    size = service.query_resolution(resolution)
    table = await service.run(service.store.get, name, size)
    etag = f'"{table.digest}-v{view}-{_TABLE_PACK_LAYOUT}"'
    headers = {"ETag": etag, "Cache-Control": "private, max-age=3600"}
    inm = request.headers.get("if-none-match")
    if inm and etag in {t.strip().removeprefix("W/") for t in inm.split(",")}:
        return Response(status_code=304, headers=headers)
    data = await service.run(_table_pack, table, name, view)
    return _pack_response(data, headers)


# --------------------------------------------------------------------------- results
async def _surface(service, result_id: str, surface: str | None):
    """(document, surface name, its document, kept SurfaceResult) of a result; the images
    are recomputed from the recipe when this process does not hold them (as the image route
    does)."""
    doc = await compare_routes._document(service, result_id)
    sname = surface or next(iter(doc["surfaces"]))
    sdoc = doc["surfaces"].get(sname)
    if sdoc is None:
        raise ApiError(404, f"surface {sname!r} is not in result {result_id!r} (has "
                       f"{', '.join(doc['surfaces'])})")
    item = service.results.get(result_id)
    surfaces = item.surfaces if item is not None else None  # read once: it may be released
    if surfaces is None:
        record = ({"document": item.document, "recipe": item.recipe} if item is not None
                  else await run_in_threadpool(service.result_disk.get, result_id))
        if record is None:
            raise ApiError(404, f"result {result_id!r}: unknown or expired")
        surfaces = await service.run(compare_routes.rebuild, service, result_id, record,
                                     item.created if item is not None else None)
    return doc, sname, sdoc, surfaces[sname]


def _map_range(name: str, values: np.ndarray) -> list[float]:
    """The value range of a map's heat-map PNG (:func:`brdfdiff.maps.map_heatmap`: its
    style's display range, else the data range of the whole map, every view)."""
    style = MAPS[name].style if name in MAPS else None
    if style is not None and style.display_range is not None:
        return [float(v) for v in style.display_range]
    return [float(values.min()), float(values.max())]


def _result_pack(result_id: str, sname: str, sdoc: dict, s, view: int) -> bytes:
    table = sdoc["table"]
    w, h = int(table["width"]), int(table["height"])
    views = int(table.get("views", 1))
    _check_view(view, views)
    rows = slice(view * h, (view + 1) * h)
    ref, test = s.reference_linear[rows], s.test_linear[rows]
    arrays = [("reference_linear", ref), ("test_linear", test)]
    if "delta_e2000" in s.maps:
        de, source = s.maps["delta_e2000"][rows], "the result's delta_e2000 map"
    else:  # the same kernel on the display images (the map was not asked for)
        de = color.delta_e2000_map(color.srgb_to_lab(s.reference_display[rows]),
                                   color.srgb_to_lab(s.test_display[rows]))
        source = "computed from the display images (the result has no delta_e2000 map)"
    arrays.append(("delta_e2000", de))
    arrays += [(m, a[rows]) for m, a in s.maps.items() if m != "delta_e2000"]
    meta = {"kind": "result", "result": result_id, "surface": sname, "table": table["name"],
            "map_ranges": {m: _map_range(m, a) for m, a in s.maps.items()},
            "width": w, "height": h, "view": view, "views": views,
            "content_digest": table["content_digest"], "delta_e2000_source": source,
            "maps": [m for m, _ in arrays[2:]], "rgb": "linear radiance, W sr^-1 m^-2",
            "light_intensity": LIGHT_INTENSITY, "light_intensity_unit": "W/sr"}
    return pack_arrays(meta, arrays)


@router.get("/v1/results/{result_id}/pixels", response_class=Response,
            responses={**_PACK_RESPONSES, **error_responses(404, 422, 503)})
async def result_pixels(
    result_id: str, service: Service,
    surface: str | None = Query(None, description="surface of the result (default: its "
                                "first)"),
    view: int = Query(0, ge=0, le=MAX_VIEW, description="view of a stack (0 for a table)"),
):
    """The per-pixel values of one view of a result, for the viewer's readout.

    ``reference_linear`` and ``test_linear`` (float32 (H, W, 3), linear RGB), ``delta_e2000``
    (float32 (H, W); from the result's map, or computed from its display images when the map
    was not asked for) and every other map of the result (float32 (H, W)).  The header's
    ``light_intensity`` (W/sr) with the table pack's ``light_distance`` and ``theta_i`` gives
    f_r = radiance / (cos(theta_i) I / d^2).
    """
    _, sname, sdoc, s = await _surface(service, result_id, surface)
    data = await service.run(_result_pack, result_id, sname, sdoc, s, view)
    return _pack_response(data, {"Cache-Control": "private, max-age=900"})


def _cell_geometry(domain: str) -> dict:
    if domain == "4d":
        edges = np.degrees(_cell_edges()).round(6).tolist()
        return {"shape": [13, 13, 13, 13], "axes": ["beta_i", "alpha_i", "beta_o", "alpha_o"],
                "edges_deg": {a: edges for a in ("beta_i", "alpha_i", "beta_o", "alpha_o")},
                "centres_deg": [-90.0 + 15.0 * k for k in range(13)],
                "picture": {"rows": 169, "cols": 169, "origin": "lower",
                            "row_axes": ["alpha_i", "alpha_o"],
                            "col_axes": ["beta_i", "beta_o"]},
                "parametrisation": "onion slices: (x, y, z) = (sin beta, cos beta sin alpha, "
                "cos beta cos alpha); bin = floor((deg + 90) / 15 + 1/2), a tie going up"}
    n = N_ISO_BINS
    theta = np.linspace(0.0, 90.0, n + 1).round(6).tolist()
    dphi = np.linspace(0.0, 180.0, n + 1).round(6).tolist()
    return {"shape": [n, n, n], "axes": ["theta_lo", "theta_hi", "dphi"],
            "edges_deg": {"theta_lo": theta, "theta_hi": theta, "dphi": dphi},
            "picture": {"rows": n, "cols": n * n, "origin": "lower",
                        "row_axes": ["theta_lo"], "col_axes": ["dphi", "theta_hi"]},
            "parametrisation": "theta_lo = min(theta_i, theta_o), theta_hi = max(...), "
            "dphi = |phi_i - phi_o| folded to [0, 180]; bin = floor(deg / width); cells "
            "with theta_lo > theta_hi do not exist"}


def _cells_pack(result_id: str, sname: str, report) -> bytes:
    meta = {"kind": "cells", "result": result_id, "surface": sname, "domain": report.domain,
            "measure": report.measure, "visible_fraction": report.visible_fraction,
            **_cell_geometry(report.domain)}
    d = np.asarray(report.cell_difference, np.float32)
    return pack_arrays(meta, [("difference", d),
                              ("seen", np.asarray(report.seen, bool).astype(np.uint8))])


@router.get("/v1/results/{result_id}/cells", response_class=Response,
            responses={**_PACK_RESPONSES, **error_responses(404, 503)})
async def result_cells(
    result_id: str, service: Service,
    surface: str | None = Query(None, description="surface of the result (default: its "
                                "first)"),
):
    """The cells of a result's blind-spot report and the layout of its picture.

    ``difference`` (float32, D_c) and ``seen`` (uint8, 1 = the table sees the cell) in the
    C order of the report's cells: ``[beta_i, alpha_i, beta_o, alpha_o]`` (4D, 13^4) or
    ``[theta_lo, theta_hi, dphi]`` (isotropic, 13^3).  The header gives the cell edges in
    degrees and which axes run along the rows and columns of the blind-spot picture
    (:func:`brdfdiff.blindspot.blindspot_image`; row 0 at the bottom).
    """
    _, sname, sdoc, s = await _surface(service, result_id, surface)
    if s.blind_spot is None or "blind_spot_image" not in sdoc:
        raise ApiError(404, "this result has no blind-spot report (blind_spot was false)")
    data = await service.run(_cells_pack, result_id, sname, s.blind_spot)
    return _pack_response(data, {"Cache-Control": "private, max-age=900"})
