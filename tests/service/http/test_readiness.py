"""Start-up readiness: /v1/health is 503 "starting" (and compare/render 503 with Retry-After)
until the warm-up has built the tables and compiled the kernels."""

from __future__ import annotations

import time

from _http_support import GGX_A, GGX_B
from fastapi.testclient import TestClient

from brdfdiff.http import create_app


def test_starting_state_gates_compare_and_render(http_settings):
    app = create_app(http_settings)
    with TestClient(app) as c:
        app.state.service.readiness.update(phase="kernels", total=7, done=3, current="model ggx")
        h = c.get("/v1/health")
        assert h.status_code == 503 and h.headers["retry-after"]
        doc = h.json()
        assert doc["status"] == "starting"
        assert doc["warmup"]["phase"] == "kernels" and doc["warmup"]["done"] == 3
        assert doc["warmup"]["total"] == 7
        r = c.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B})
        assert r.status_code == 503 and r.headers["retry-after"]
        assert r.json()["detail"].startswith("starting: warm-up kernels 3/7")
        assert c.post("/v1/render", json={"brdf": GGX_A}).status_code == 503
        assert c.get("/v1/surfaces").status_code == 200  # listings answer meanwhile
        app.state.service.readiness.update(phase="ready")
        assert c.get("/v1/health").json()["status"] == "ok"
        assert c.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B}
                      ).status_code == 200


def test_real_warmup_thread_reaches_ready(http_settings):
    app = create_app(http_settings, warmup=True)
    seen = set()
    with TestClient(app) as c:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            h = c.get("/v1/health")
            seen.add(h.status_code)
            if h.status_code == 200:
                break
            assert h.json()["status"] == "starting"
            time.sleep(0.05)
        doc = h.json()
        assert h.status_code == 200, doc
        w = doc["warmup"]
        assert w["phase"] == "ready" and w["done"] == w["total"] > 0 and w["error"] is None
        t0 = time.perf_counter()
        r = c.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B})
        assert r.status_code == 200
        assert time.perf_counter() - t0 < 5.0  # compiled already: no stall on first compare
        # then the other recipes and the stacks are built in the background, and health says
        # when that is over (benchmarks wait for it)
        while time.monotonic() < deadline:
            w = c.get("/v1/health").json()["warmup"]
            if w["background"] != "building":
                break
            assert w["background_left"] > 0
            time.sleep(0.05)
        assert w["background"] in ("none", "done") and w["background_left"] == 0, w
    assert 503 in seen  # the warm-up takes at least one poll
