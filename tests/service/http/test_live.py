"""``brdfdiff serve`` as a real process on loopback, driven with httpx."""

from __future__ import annotations

import re
import signal

import httpx
import pytest
from _http_support import GGX_A, GGX_B, ServeProcess

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def live_server(http_tables, tmp_path_factory):
    with ServeProcess(tmp_path_factory.mktemp("live"), http_tables) as server:
        server.wait_for(server.ready)  # the start-up warm-up compiles kernels
        yield server


def test_live_compare_and_download(live_server):
    base = live_server.base
    with httpx.Client(base_url=base, timeout=30) as c:
        assert c.get("/v1/health").json()["status"] == "ok"
        r = c.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B, "maps": ["flip"],
                                          "surfaces": ["surface2"]})
        assert r.status_code == 200, r.text
        doc = r.json()
        assert doc["surfaces"]["surface2"]["metrics"]["rmse"] > 0
        png = c.get(doc["surfaces"]["surface2"]["maps"]["flip"])
        assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
        t = c.get("/v1/tables/surface2")
        assert t.status_code == 200 and t.content[:8] == b"\x89HDF\r\n\x1a\n"
        assert int(t.headers["content-length"]) == len(t.content)
        assert c.get("/v1/tables/surface2",
                     headers={"If-None-Match": t.headers["etag"]}).status_code == 304
        assert c.get("/").status_code == 200
        assert c.post("/v1/compare", json={"reference": {"model": "x"}, "test": GGX_B}
                      ).status_code == 422


def test_live_clean_shutdown(live_server):
    proc = live_server.proc
    live_server.stop(signal.SIGINT, timeout=15)
    out = live_server.output()
    assert proc.returncode == 0, out
    assert re.search(r"ready: \d+ tables", out), out
    assert "Application shutdown complete" in out
