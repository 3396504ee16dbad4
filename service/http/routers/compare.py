"""Compare resource: ``POST /v1/compare`` and the kept results with their images."""

from __future__ import annotations

import os
import re
import time
from dataclasses import replace

from fastapi import APIRouter, Depends, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import JSONResponse, Response
from starlette.concurrency import run_in_threadpool

from brdfdiff.blindspot import blindspot_figure_png
from brdfdiff.engine import compare_many
from brdfdiff.maps import MAP_NAMES
from brdfdiff.request import CompareRequest
from brdfdiff.results import SurfaceResult

from .. import encode
from ..bodies import body_doc, load_brdf_part, parse_options, read_body, resolve_brdf
from ..deps import Service, require_ready, require_token
from ..errors import ApiError, error_responses
from ..progress import JOB_ID, ReportingStore
from ..runtime import StoredResult
from ..schemas import (
    BatchBody,
    BatchResponse,
    CompareBody,
    CompareOptions,
    CompareResponse,
    JobProgress,
)

__all__ = ["router", "RENDERS", "BLIND_SPOT_IMAGE"]

#: The two renders every result keeps (besides the maps it was asked for).
RENDERS = ("reference", "test")
#: The blind-spot picture of a result (PNG only).
BLIND_SPOT_IMAGE = "blindspot"
IMAGE_NAMES = "|".join((*MAP_NAMES, *RENDERS, BLIND_SPOT_IMAGE))
#: Result ids (:meth:`ResultStore.new_id`): the only names looked up in the shared directory.
_RESULT_ID = re.compile(r"^[A-Za-z0-9_-]{8,64}$")
#: Answered in ``X-Brdfdiff-Process`` by the image route (which process served it).
_PID = str(os.getpid())

router = APIRouter(tags=["compare"])

#: Tests of a batch computed per worker job (the batch runs its jobs one after another, so
#: other requests interleave with a long batch).
BATCH_CHUNK = 8


def _options(service, opts) -> CompareRequest:
    """The options of a compare, checked once at this edge
    (:meth:`brdfdiff.request.CompareRequest.build`: 422 or 404 naming the field, the message
    the Python API and the CLI give); everything below trusts the request.  The resolution
    must also be one the service allows (its policy)."""
    size = service.resolution(opts.resolution)
    return CompareRequest.build(
        surfaces=opts.surfaces, metrics=opts.metrics, maps=opts.maps, resolution=size,
        region=opts.region, implementation=opts.implementation, blind_spot=opts.blind_spot,
        blind_spot_measure=opts.blind_spot_measure,
        blind_spot_samples=opts.blind_spot_samples,
        blind_spot_domain=opts.blind_spot_domain, known_surfaces=service.store.names)


def _recipe_json(recipe: dict) -> dict:
    """A result's recipe as written to the shared directory: the request as JSON."""
    return {**recipe, "options": recipe["options"].to_json()}


def _kept_request(options) -> CompareRequest:
    """The request of a kept recipe: the object itself (this process kept it), or read back
    from the JSON of the shared directory (:meth:`CompareRequest.from_json`)."""
    return options if isinstance(options, CompareRequest) else CompareRequest.from_json(options)


def _compute(service, ref, tests: list, request: CompareRequest,
             job: str | None = None) -> list[tuple[dict, dict[str, SurfaceResult]]]:
    """``[(document, kept surfaces)]``, one per test, by :func:`brdfdiff.engine.compare_many`
    (the reference side prepared once).  With ``request.images_only`` no metric is computed
    (the document is then not the result's: a caller keeps its recorded one).  ``job``:
    report the progress of the work to that job's entry of ``service.jobs``
    (:mod:`..progress`)."""
    store = service.store
    if job is not None:
        service.jobs.update(job, "preparing")
        store = ReportingStore(store, service.jobs, job, request.surfaces)
    results = compare_many(ref, tests, store=store,
                           reference_cache=service.reference_cache, request=request)
    # the display images stay float: they are quantised only if their PNG is asked for
    # (most clients read the numbers only; that saves 1-2 ms per compare), and the
    # reference's is the reference cache's shared array
    return [(result.to_json(), dict(result.surfaces)) for result in results]


def _publish(service, root: str, doc: dict, kept: dict, recipe: dict) -> dict:
    """Give a computed result its id and URLs; keep it in memory and in the shared directory
    (its record holds the recipe, so any process can recompute its images)."""
    results = service.results
    rid = results.new_id()
    base = f"{root}/v1/results/{rid}"
    for n, s in doc["surfaces"].items():
        q = f"?surface={n}"
        s["maps"] = {m: f"{base}/{m}.png{q}" for m in kept[n].maps}
        s["renders"] = {r: f"{base}/{r}.png{q}" for r in RENDERS}
        if kept[n].blind_spot is not None:
            s["blind_spot_image"] = f"{base}/{BLIND_SPOT_IMAGE}.png{q}"
    doc = {"id": rid, "expires_in_s": service.settings.result_ttl_s, **doc}
    results.put(StoredResult(id=rid, document=doc, surfaces=kept, recipe=recipe))
    if service.shared_results:  # another process may be asked for its maps
        service.result_disk.put(rid, doc, _recipe_json(recipe), time.time())
    return doc


def _compare_job(service, root, ref, ref_entry, tests, request: CompareRequest,
                 job: str | None = None):
    """Worker job: compute and publish the results of ``tests`` ([(brdf, entry)]); ``job``
    names the progress entry to report to (:mod:`..progress`)."""
    docs = []
    service.jobs.update(job, "preparing")
    pairs = _compute(service, ref, [t for t, _ in tests], request, job=job)
    service.jobs.update(job, "publishing")
    for (doc, kept), (_, entry) in zip(pairs, tests, strict=True):
        recipe = {"reference": ref_entry, "test": entry, "options": request}
        docs.append(_publish(service, root, doc, kept, recipe))
    return docs


def _root(request: Request) -> str:
    return request.scope.get("root_path", "").rstrip("/")


@router.post("/v1/compare", response_model=CompareResponse,
             responses=error_responses(401, 404, 413, 415, 422, 503),
             openapi_extra=body_doc(CompareBody, {
                 "reference": "reference BRDF: a measured file (optionally .gz) or a JSON "
                 "spec or {\"id\": \"sha256:...\"}",
                 "test": "test BRDF: a measured file (optionally .gz) or a JSON spec or "
                 "{\"id\": \"sha256:...\"}"}),
             dependencies=[Depends(require_token), Depends(require_ready)])
async def compare(request: Request, service: Service,
                  job: str | None = Query(None, pattern=JOB_ID.pattern,
                                          description="a client-chosen id (8-64 of "
                                          "A-Za-z0-9_-): while this request runs, GET "
                                          "/v1/jobs/{job} says what it is doing")):
    """Compare two BRDFs on one or more surfaces: metrics plus map/render URLs.

    JSON body (analytic specs, or ``{"id": "sha256:..."}`` of files stored with
    ``POST /v1/brdfs``) or multipart/form-data with parts ``reference`` and ``test`` (file
    uploads, optionally gzip, or JSON specs) and ``options`` (the other fields as JSON).
    With ``?job=ID``, ``GET /v1/jobs/ID`` reports its progress meanwhile (phase, surface,
    elapsed seconds).
    """
    jobs = service.jobs
    jobs.start(job, steps=0)
    try:
        raw_options, raw = await read_body(request, service, ("reference", "test"))
        checked = _options(service, parse_options(CompareOptions, raw_options))
        jobs.update(job, "receiving", steps=len(checked.surfaces))
        ref, ref_entry = await load_brdf_part(service, "reference", raw["reference"])
        test = await load_brdf_part(service, "test", raw["test"])
        jobs.update(job, "queued")
        docs = await service.run(_compare_job, service, _root(request), ref, ref_entry,
                                 [test], checked, job)
    except BaseException:
        jobs.update(job, "failed")
        raise
    jobs.update(job, "done")
    return JSONResponse(docs[0])


@router.get("/v1/jobs/{job}", response_model=JobProgress, responses=error_responses(404))
async def job_progress(job: str, service: Service):
    """What the ``POST /v1/compare?job=ID`` named ``job`` is doing: its phase (receiving,
    queued, preparing, table, comparing, publishing, done, failed), the surface and its
    place among the request's surfaces, and the seconds since the request began and since
    the phase began.  Kept a minute after the compare ends; 404 for an id this process does
    not know (never named, expired, or run by another process)."""
    doc = service.jobs.get(job) if JOB_ID.match(job) else None
    if doc is None:
        raise ApiError(404, f"job {job!r}: unknown here (never started, ended over a minute "
                       "ago, or run by another process)")
    return doc


@router.post("/v1/compare/batch", response_model=BatchResponse,
             responses=error_responses(401, 404, 413, 415, 422, 503),
             dependencies=[Depends(require_token), Depends(require_ready)])
async def compare_batch(request: Request, service: Service, body: BatchBody):
    """Compare one reference with up to ``BRDFDIFF_MAX_BATCH`` tests: one result per test,
    in order, each the same as ``POST /v1/compare`` of that pair gives.

    The reference is shaded and its display side prepared once for the whole batch.  JSON
    only: send measured files once with ``POST /v1/brdfs`` and name them by id.
    """
    t0 = time.perf_counter()
    cap = service.settings.max_batch
    if len(body.tests) > cap:
        raise ApiError(422, f"tests: {len(body.tests)} tests, at most {cap} per batch "
                       "(BRDFDIFF_MAX_BATCH)")
    checked = _options(service, CompareOptions.model_validate(
        body.model_dump(exclude={"reference", "tests"})))
    ref, ref_entry = await load_brdf_part(service, "reference", body.reference)
    tests = [await load_brdf_part(service, f"tests[{i}]", t) for i, t in enumerate(body.tests)]
    root = _root(request)
    docs = []
    for k in range(0, len(tests), BATCH_CHUNK):
        docs += await service.run(_compare_job, service, root, ref, ref_entry,
                                  tests[k:k + BATCH_CHUNK], checked)
    return JSONResponse({"reference": docs[0]["reference"], "count": len(docs),
                         "results": docs,
                         "timings_ms": {"total": round(1e3 * (time.perf_counter() - t0), 3)}})


def rebuild(service, rid: str, record: dict, created: float | None = None) -> dict:
    """Worker job: recompute the images of a result from its recipe (kept by another process,
    evicted from this one's memory, or past its image window) and keep it in memory;
    ``created`` (monotonic seconds) keeps the lifetime of a result this process holds.

    Returns the recomputed surfaces (name -> SurfaceResult) as computed: the store may
    release them at once (``result_images=0``), so a caller uses these, not the stored ones.
    """
    recipe = record["recipe"]
    try:
        ref, _ = resolve_brdf(service, "reference", recipe["reference"])
        test, _ = resolve_brdf(service, "test", recipe["test"])
    except ApiError as exc:
        raise ApiError(exc.status, f"result {rid!r}: {exc.detail}") from None
    # the renders, maps and blind spot only: the metrics are in the recorded document
    images_only = replace(_kept_request(recipe["options"]), metrics=(), images_only=True)
    [(_, kept)] = _compute(service, ref, [test], images_only)
    item = StoredResult(id=rid, document=record["document"], surfaces=kept, recipe=recipe)
    if created is not None:
        item.created = created
    service.results.put(item)
    return kept


async def _document(service, result_id: str) -> dict:
    """The document of a result: from memory, else read from the shared data directory on a
    thread (the event loop never waits on the disk)."""
    item = service.results.get(result_id)
    if item is not None:
        return item.document
    record = (await run_in_threadpool(service.result_disk.get, result_id)
              if _RESULT_ID.match(result_id) else None)
    if record is None:
        raise ApiError(404, f"result {result_id!r}: unknown or expired")
    return record["document"]


@router.get("/v1/results/{result_id}", response_model=CompareResponse,
            responses=error_responses(404))
async def result_doc(result_id: str, service: Service):
    """The JSON document of a kept compare result (whichever process computed it)."""
    return JSONResponse(await _document(service, result_id))


@router.get("/v1/results/{result_id}/{image}", response_class=Response,
            responses={200: {"description": "PNG (display / heat map) or EXR (float32)",
                             "content": {"image/png": {}, "image/x-exr": {}}},
                       **error_responses(404, 422, 503)})
async def result_image(
    result_id: str, service: Service,
    image: str = PathParam(..., description=f"({IMAGE_NAMES}).(png|exr)"),
    surface: str | None = Query(None, description="surface of the result (default: its "
                                "first)"),
):
    """A map (heat-map PNG or float EXR) or a render (sRGB PNG or linear EXR) of a result.

    Works on every process of the service: an image is kept in the shared data directory once
    encoded, and a result computed elsewhere is recomputed from its recipe when needed.
    """
    doc = await _document(service, result_id)
    stem, _, ext = image.rpartition(".")
    if ext not in ("png", "exr") or stem not in (*MAP_NAMES, *RENDERS, BLIND_SPOT_IMAGE) or (
            stem == BLIND_SPOT_IMAGE and ext != "png"):
        raise ApiError(404, f"image {image!r}: expected ({IMAGE_NAMES}).(png|exr) "
                       f"({BLIND_SPOT_IMAGE}: png only)")
    sname = surface or next(iter(doc["surfaces"]))
    sdoc = doc["surfaces"].get(sname)
    if sdoc is None:
        raise ApiError(404, f"surface {sname!r} is not in result {result_id!r} (has "
                       f"{', '.join(doc['surfaces'])})")
    if stem == BLIND_SPOT_IMAGE and "blind_spot_image" not in sdoc:
        raise ApiError(404, "this result has no blind-spot report (blind_spot was false)")
    if stem not in RENDERS and stem != BLIND_SPOT_IMAGE and stem not in sdoc.get("maps", {}):
        raise ApiError(404, f"map {stem!r} was not computed for this result (request it "
                       "in 'maps')")
    media = "image/png" if ext == "png" else "image/x-exr"
    headers = {"Cache-Control": "private, max-age=900", "X-Brdfdiff-Process": _PID}
    item = service.results.get(result_id)
    key = (sname, image)
    data = None
    surfaces = None
    if item is not None:
        with item.lock:
            data = item.encoded.get(key)
            surfaces = item.surfaces  # read once: the store may release it
    # disk reads and writes on a thread: the event loop never waits on the disk
    if data is None:
        data = await run_in_threadpool(service.result_disk.get_image, result_id, sname, image)
        if data is not None:
            return Response(data, media_type=media, headers=headers)
    if data is None:
        if surfaces is None:  # kept elsewhere, or its images released
            record = ({"document": item.document, "recipe": item.recipe} if item is not None
                      else await run_in_threadpool(service.result_disk.get, result_id))
            if record is None:
                raise ApiError(404, f"result {result_id!r}: unknown or expired")
            surfaces = await service.run(rebuild, service, result_id, record,
                                         item.created if item is not None else None)
            item = service.results.get(result_id)
        data = await service.pool.run(_encode, stem, ext, surfaces[sname], sname)
        if item is not None:
            with item.lock:
                item.encoded[key] = data
        await run_in_threadpool(service.result_disk.put_image, result_id, sname, image, data)
    return Response(data, media_type=media, headers=headers)


def _encode(stem: str, ext: str, s: SurfaceResult, sname: str) -> bytes:
    if stem == BLIND_SPOT_IMAGE:
        return blindspot_figure_png(s.blind_spot, sname)
    if stem in RENDERS:
        disp = s.reference_display if stem == "reference" else s.test_display
        lin = s.reference_linear if stem == "reference" else s.test_linear
        return encode.png_bytes(disp) if ext == "png" else encode.exr_bytes(lin)
    if ext == "png":
        return encode.heatmap_png(stem, s.maps[stem])
    return encode.exr_bytes(s.maps[stem])
