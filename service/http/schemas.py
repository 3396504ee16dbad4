"""Request and response models of the HTTP API (pydantic), used for validation and OpenAPI."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictInt, StrictStr

__all__ = ["CompareOptions", "CompareBody", "RenderOptions", "RenderBody", "ErrorBody",
           "CompareResponse", "SurfaceInfo", "Health", "ModelSchema", "MetricsInfo",
           "BRDF_SPEC_DOC", "EXAMPLE_COMPARE", "BatchBody", "BatchResponse", "BrdfInfo",
           "JobProgress"]

BRDF_SPEC_DOC = (
    "Analytic material spec: {\"model\": NAME, \"params\": {...}, \"name\": optional} or "
    "{\"lobes\": [spec, ...]} (a sum). Models and parameter ranges: GET /v1/models. Or "
    "{\"id\": \"sha256:...\"}: a measured file stored with POST /v1/brdfs (404 'upload it "
    "again' once evicted). Measured files (MERL .binary, UTIA .bin, RGL .bsdf, brdfdiff .h5, "
    "each optionally .gz) may also be sent as multipart/form-data file parts."
)

EXAMPLE_COMPARE = {
    "reference": {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}},
    "test": {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}},
    "surfaces": ["surface2"],
    "metrics": ["rmse", "delta_e2000", "ssim"],
    "maps": ["delta_e2000", "flip"],
    "resolution": [320, 240],
    "region": "image",
}

_Names = list[StrictStr]


def _choice(default: str, choices, description: str):
    """A field whose value is one of ``choices``: documented as an enum in the OpenAPI
    schema, and checked with the other fields by :meth:`brdfdiff.request.CompareRequest.build`
    (the same message the Python API and the CLI give), not by pydantic."""
    return Field(default, description=description,
                 json_schema_extra={"type": "string", "enum": list(choices)})


class CompareOptions(BaseModel):
    """Everything of a compare request except the two BRDFs (the multipart ``options`` part)."""

    model_config = ConfigDict(extra="forbid")

    surfaces: _Names | None = Field(
        None, min_length=1, max_length=16,
        description="Table names (GET /v1/surfaces); default: the one that sees most of the "
                    "pair's domain, waves-iso for an isotropic pair, waves otherwise "
                    "(reproducibility.surface_choice says which and why).")
    metrics: _Names | None = Field(
        None, min_length=1, max_length=32,
        description="Metric names (GET /v1/metrics); default rmse, psnr, delta_e2000, ssim, "
        "c_ssim.")
    maps: _Names | None = Field(
        None, max_length=4,
        description="Difference maps to compute and keep for download: delta_e2000, ssim, "
        "flip, abs_diff; default none (the two renders are always downloadable).")
    resolution: list[StrictInt] | None = Field(
        None, min_length=2, max_length=2,
        description="Table size [W, H], one of the allowed sizes (GET /v1/health); default the "
        "server's default (640x480).")
    region: Any = _choice(
        "image", ("image", "lit"),
        "Metrics over the whole image (as the paper) or lit pixels only.")
    implementation: Any = _choice(
        "fast", ("fast", "reference"),
        "Metric implementations: ours (fast) or the libraries' (reference: "
        "scikit-image, colour-science, flip-evaluator, numpy); the reproducibility record "
        "says which ran.")
    blind_spot: bool = Field(
        True, description="Report per surface what share of the BRDF difference over the "
        "whole domain of direction pairs the surface sees (surfaces.NAME.blind_spot).")
    blind_spot_measure: Any = _choice(
        "log_luminance", ("log_luminance", "luminance"),
        "Blind-spot measure: cosine-weighted squared difference "
        "of log(1e-3 + Y) (default) or of the luminance Y.")
    blind_spot_samples: int = Field(
        1, ge=1, le=3, description="Blind-spot density: samples per axis and cell (n^4 per "
        "onion cell, n^3 per isotropic box).")
    blind_spot_domain: Any = _choice(
        "auto", ("auto", "4d", "isotropic"), "Which cells the blind-spot report counts: auto "
        "(default) takes "
        "the 1,183 cells of the isotropic domain when both BRDFs are isotropic and the 13^4 "
        "onion cells of the 4D domain otherwise (surfaces.NAME.blind_spot.domain; "
        "reproducibility.blind_spot.isotropy says how each side was decided).")


class CompareBody(CompareOptions):
    """A compare request as a JSON body."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"example": EXAMPLE_COMPARE})

    reference: dict[str, Any] = Field(description="The reference BRDF. " + BRDF_SPEC_DOC)
    test: dict[str, Any] = Field(description="The approximation. " + BRDF_SPEC_DOC)


class RenderOptions(BaseModel):
    """Options of a render request (the multipart ``options`` part)."""

    model_config = ConfigDict(extra="forbid")

    surface: StrictStr = Field("surface2", description="Table name.")
    resolution: list[StrictInt] | None = Field(None, min_length=2, max_length=2,
                                               description="Table size [W, H].")
    format: Literal["png", "exr"] = Field(
        "png", description="png: tone-mapped sRGB preview (99th-percentile exposure); exr: "
        "linear float32 radiance.")


class RenderBody(RenderOptions):
    """A render request as a JSON body."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"example": {
        "brdf": {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}},
        "surface": "surface2", "resolution": [320, 240], "format": "png"}})

    brdf: dict[str, Any] = Field(description="The BRDF. " + BRDF_SPEC_DOC)


class BatchBody(CompareOptions):
    """One reference compared with many tests (JSON body only; send measured files first
    with POST /v1/brdfs and name them by id)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"example": {
        "reference": {"id": "sha256:" + "0" * 64},
        "tests": [{"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}},
                  {"model": "ggx", "params": {"alpha_x": 0.35, "alpha_y": 0.3}}],
        "surfaces": ["surface2"], "metrics": ["rmse", "delta_e2000"]}})

    reference: dict[str, Any] = Field(description="The reference BRDF. " + BRDF_SPEC_DOC)
    tests: list[dict[str, Any]] = Field(
        min_length=1, description="The approximations, each as a BRDF above; at most "
        "BRDFDIFF_MAX_BATCH (default 100). Results come back in this order.")


class ErrorBody(BaseModel):
    """Every error response: ``detail`` names the field or file at fault."""

    detail: str


class UnseenRegion(BaseModel):
    description: str = Field(description='e.g. "max(θi, θo) 75–90°, θh 0–5°: 31 % of the '
                             'difference"')
    theta_max_deg: list[float] = Field(description="band of max(theta_i, theta_o), degrees")
    theta_h_deg: list[float] = Field(description="band of the half-vector angle, degrees")
    fraction: float = Field(description="share of the whole-domain difference in this region "
                            "that the surface does not see")


class BlindSpot(BaseModel):
    """How much of the BRDF difference the surface sees (docs/blindspot.md)."""

    visible_fraction: float | None = Field(
        description="sum of the difference D_c over the cells (of the report's domain) the "
        "surface sees / over all cells; null (with reason) when the two BRDFs do not differ")
    domain_error: float = Field(description="sqrt(sum D_c / sum W_c): renderer-free BRDF "
                                "distance over the whole domain")
    seen_error: float | None = Field(description="the same over the seen cells only")
    unseen_regions: list[UnseenRegion]
    measure: str
    samples_per_cell: int
    domain: Literal["4d", "isotropic"] = Field(
        description="the cells counted: the 13^4 onion cells of the 4D domain, or the 1,183 "
        "cells [theta_lo, theta_hi, dphi] of the isotropic domain (both BRDFs isotropic)")
    reason: str | None = Field(None, description="why visible_fraction is null")


class SurfaceResultOut(BaseModel):
    metrics: dict[str, float | str] = Field(
        description="Metric values (non-finite values as \"inf\", \"-inf\", \"nan\").")
    maps: dict[str, str] = Field(description="Map name -> PNG heat-map URL; replace .png by "
                                 ".exr for the float map.")
    renders: dict[str, str] = Field(description="reference / test -> PNG URL (.exr: linear).")
    table: dict[str, Any]
    timings_ms: dict[str, float]
    missing_pixels: int = Field(0, description="pixels left out of every metric and map: the "
                                "reference or the test has no measurement there (a missing "
                                "MERL bin; README, Missing measurements)")
    blind_spot: BlindSpot | None = Field(None, description="absent when blind_spot is false")
    blind_spot_image: str | None = Field(
        None, description="PNG URL of the seen and unseen difference on the unfolded cells "
        "of the report's domain (onion-slice layout, or theta_lo x theta_hi blocks per dphi)")


class CompareResponse(BaseModel):
    id: str = Field(description="Result id for GET /v1/results/{id}/...")
    expires_in_s: float
    reference: dict[str, Any]
    test: dict[str, Any]
    surfaces: dict[str, SurfaceResultOut]
    reproducibility: dict[str, Any] = Field(
        description="What reproduces the result: versions and environment, region, display, "
        "tables (names, sizes, content digests), metrics, blind-spot settings, and "
        "surface_choice: which surfaces "
        "were compared and why, {\"chosen\": \"named\", \"surfaces\": [...], \"reason\"} "
        "when the request named them, else {\"chosen\": \"default\", \"surfaces\": "
        "[\"waves-iso\"] or [\"waves\"], \"domain\": \"isotropic\" or \"4d\", "
        "\"reason\"} (brdfdiff.surface_choice: the surface that sees most of the pair)")


class BatchResponse(BaseModel):
    reference: dict[str, Any] = Field(description="The reference BRDF's description")
    count: int = Field(description="Number of results (= number of tests)")
    results: list[CompareResponse] = Field(
        description="One compare result per test, in the order of the request; each has its "
        "own id and map URLs, exactly as POST /v1/compare returns them")
    timings_ms: dict[str, float] = Field(description="total: server time of the whole batch")


class BrdfInfo(BaseModel):
    """An uploaded measured BRDF in the server's store."""

    id: str = Field(description="sha256:<64 hex digits> of the decompressed file; use "
                    "{\"id\": ...} wherever a BRDF goes")
    format: str = Field(description="merl, utia, rgl or brdfdiff-grid")
    filename: str = Field(description="the uploaded file name (a .gz suffix removed)")
    size_bytes: int = Field(description="size of the decompressed file in bytes")
    stored_at: float = Field(description="when it was first stored (Unix seconds)")
    created: bool | None = Field(None, description="POST only: true when this upload stored "
                                 "it, false when the server had it already")


class SurfaceInfo(BaseModel):
    """One direction table of ``GET /v1/surfaces``: its state, and its figures once ready."""

    name: str
    state: Literal["ready", "building", "pending", "missing"] = Field(
        "ready", description="ready: the table is loaded and the fields below are filled; "
        "building: it is being read or built now; pending: not built yet (the warm-up or a "
        "background build gets to it, or the first request that needs it); missing: not "
        "built and this server does not build tables (its settings' build_missing is "
        "false). Only a "
        "ready table has resolution figures, coverage, dark_fraction and content_digest; "
        "the listing never waits for a build")
    description: str
    surface: str
    resolution: list[int] = Field(description="the table's size (W, H); for a table not "
                                  "ready yet, the size it is being built at")
    coverage_4d: float | None = Field(None, description="occupied share of the 28,561 "
                                      "onion-slice cells (the 4D domain; a stack: the union "
                                      "of its views); null until ready")
    coverage_iso: float | None = Field(None, description="occupied share of the 1,183 cells "
                                       "of the isotropic domain (theta_i, theta_o, "
                                       "|phi_i - phi_o|, folded by reciprocity; "
                                       "tables/FORMAT.md); null until ready")
    dark_fraction: float | None = Field(None, description="null until ready")
    parameters: dict[str, Any]
    scene: dict[str, Any] | None = None
    content_digest: str | None = Field(None, description="null until ready")
    table_url: str


class JobProgress(BaseModel):
    """What a ``POST /v1/compare?job=ID`` is doing (``GET /v1/jobs/{job}``)."""

    job: str
    phase: Literal["receiving", "queued", "preparing", "table", "comparing", "publishing",
                   "done", "failed"] = Field(
        description="receiving: the body is read and the BRDFs parsed; queued: waiting for "
        "a worker; preparing: the reference side and the blind-spot integral; table: "
        "`surface` is being read or built; comparing: shading and metrics on `surface`; "
        "publishing: keeping the result; done or failed: the response is sent")
    surface: str | None = Field(description="the surface of the table and comparing phases")
    step: int = Field(description="that surface's place among the request's (1-based; 0 "
                      "before the first)")
    steps: int = Field(description="surfaces in the request (0 until the body is read)")
    elapsed_s: float = Field(description="seconds since the request began (to its end once "
                             "done or failed)")
    phase_elapsed_s: float = Field(description="seconds in the current phase")


class Health(BaseModel):
    status: str = Field(description='"ok" when ready; "starting" (HTTP 503) during warm-up')
    version: str
    warmup: dict[str, Any] = Field(
        default_factory=dict,
        description="start-up warm-up: phase (pending, tables, kernels, ready, failed, stopped), "
        "done, total, current step, elapsed_s, error; background (none, building, done: "
        "the other recipes and the view stacks, built after ready) and background_left")
    tables: dict[str, Any]
    resolutions: list[list[int]]
    default_resolution: list[int] | None
    workers: int
    jobs_in_flight: int
    results_kept: int


class ModelSchema(BaseModel):
    model_config = ConfigDict(extra="allow")

    name: str
    description: str
    params: list[dict[str, Any]]


class MetricsInfo(BaseModel):
    metrics: list[dict[str, Any]]
    default_metrics: list[str]
    maps: list[str]
