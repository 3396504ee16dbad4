"""Materials resource: ``GET /v1/models`` (analytic BRDFs) and ``GET /v1/metrics``."""

from __future__ import annotations

import math

from fastapi import APIRouter

from brdfdiff.brdf import model_schemas
from brdfdiff.maps import MAP_NAMES
from brdfdiff.metrics import DEFAULT_METRICS, METRICS

from ..schemas import MetricsInfo, ModelSchema

__all__ = ["router"]

router = APIRouter(tags=["materials"])


@router.get("/v1/models", response_model=list[ModelSchema])
async def models():
    """Analytic BRDF models with their parameter schemas (name, type, unit, range, default)."""
    return model_schemas()


def _bound(v):
    v = float(v)
    return v if math.isfinite(v) else ("inf" if v > 0 else "-inf")


@router.get("/v1/metrics", response_model=MetricsInfo)
async def metrics():
    """Metric registry (direction, range, input domain) and difference-map names."""
    items = [{"name": n, "direction": s.direction, "range": [_bound(v) for v in s.value_range],
              "input": s.input, "reference": s.reference,
              "extra": [f"{n}_{k}" for k in s.stats]} for n, s in METRICS.items()]
    return {"metrics": items, "default_metrics": list(DEFAULT_METRICS), "maps": list(MAP_NAMES)}
