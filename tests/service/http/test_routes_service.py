"""The service router: /v1/health, the viewer, the OpenAPI document."""

from __future__ import annotations

from _http_support import error_detail as _detail

SHIPPED = {"sphere", "blob", "surface1", "surface2", "surface3"}




# ------------------------------------------------------------------------- service info
def test_health(client):
    r = client.get("/v1/health")
    assert r.status_code == 200
    doc = r.json()
    assert doc["status"] == "ok"
    assert set(doc["tables"]["loaded"]) == set(doc["tables"]["available"]) >= SHIPPED
    assert [160, 120] in doc["resolutions"] and doc["default_resolution"] == [160, 120]


def test_openapi_and_docs(client):
    spec = client.get("/openapi.json").json()
    for path in ("/v1/health", "/v1/surfaces", "/v1/tables/{name}", "/v1/models",
                 "/v1/compare", "/v1/results/{result_id}", "/v1/results/{result_id}/{image}",
                 "/v1/render", "/v1/metrics"):
        assert path in spec["paths"], path
    content = spec["paths"]["/v1/compare"]["post"]["requestBody"]["content"]
    assert {"application/json", "multipart/form-data"} <= set(content)
    assert "15 min" in spec["info"]["description"] or "900 s" in spec["info"]["description"]
    assert "at most 64" in spec["info"]["description"]
    assert client.get("/docs").status_code == 200


def test_viewer_served(client):
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert "web/app.js" in r.text
    for asset, kind in (("app.js", "javascript"), ("style.css", "css")):
        a = client.get(f"/web/{asset}")
        assert a.status_code == 200 and kind in a.headers["content-type"]


def test_unknown_route_and_method(client):
    assert _detail(client.get("/v1/nothing"), 404)
    assert _detail(client.get("/v1/compare"), 405)
