"""``brdfdiff serve`` as a real process on loopback, driven with httpx."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import shutil
import sys

import httpx
import pytest
from _http_support import GGX_A, GGX_B, free_port, wait_ready


@pytest.fixture(scope="module")
def live_server(http_tables):
    port = free_port()
    env = {**os.environ, "BRDFDIFF_DEFAULT_RESOLUTION": "160x120", "BRDFDIFF_WORKERS": "2"}
    env.pop("BRDFDIFF_TOKEN", None)
    exe = shutil.which("brdfdiff")
    cmd = [exe] if exe else [sys.executable, "-m", "brdfdiff.cli"]
    proc = subprocess.Popen(
        [*cmd, "serve", "--port", str(port), "--tables", str(http_tables)], env=env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    base = f"http://127.0.0.1:{port}"
    try:
        wait_ready(base, proc, timeout=240)  # the start-up warm-up compiles kernels
        yield base, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def test_live_compare_and_download(live_server):
    base, _ = live_server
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
    _, proc = live_server
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=15)
    assert proc.returncode == 0, out
    assert re.search(r"ready: \d+ tables", out), out
    assert "Application shutdown complete" in out
