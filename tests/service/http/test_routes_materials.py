"""The materials router: /v1/models and /v1/metrics."""

from __future__ import annotations


def test_models(client):
    from brdfdiff.brdf import model_schemas

    r = client.get("/v1/models")
    assert r.status_code == 200
    assert r.json() == model_schemas()
    ggx = next(m for m in r.json() if m["name"] == "ggx")
    assert {p["name"] for p in ggx["params"]} == {"alpha_x", "alpha_y", "f0"}


def test_metrics_listing(client):
    from brdfdiff.metrics import DEFAULT_METRICS, METRICS

    doc = client.get("/v1/metrics").json()
    assert [m["name"] for m in doc["metrics"]] == list(METRICS)
    assert doc["default_metrics"] == list(DEFAULT_METRICS)
    assert doc["maps"] == ["delta_e2000", "ssim", "flip", "abs_diff"]
