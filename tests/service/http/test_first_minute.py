"""The first minute of a fresh ``brdfdiff serve``: honest while it warms up.

Each server is the real one (``_hooked_serve.py``: ``brdfdiff serve`` with a table build or a
compare held open for a known time, announced by a marker file), on loopback, with an empty
table directory, so the warm-up builds its tables at 160x120.  The browser is the real
Chromium.

* The viewer opened during the warm-up shows its progress, then enables Compare and compares
  once the service is ready, without a reload; a compare shows its phase while it runs.
* ``GET /v1/surfaces`` answers at once while a table is being built, with each table's state.
* ``GET /v1/jobs/{job}`` names the table a compare is waiting for.
* ``/docs`` renders with every request of the page kept on loopback.
"""

from __future__ import annotations

import re
import threading
import time

import httpx
import pytest
from _http_support import (
    CHROMIUM,
    GGX_A,
    GGX_B,
    NO_CHROMIUM,
    ServeProcess,
    chromium,
    serve_in_thread,
)

#: Seconds each held table build sleeps before building (the five warm-up tables: 5 x this).
HOLD_S = 2.0
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason=NO_CHROMIUM)


@pytest.fixture
def browser():
    with chromium() as b:
        yield b


def _health(server: ServeProcess) -> dict:
    return server.health() or {}


@pytest.mark.slow
@needs_chromium
def test_viewer_follows_the_warmup_then_compares(tmp_path, browser):
    # every table build is held HOLD_S, every compare 2 s; the kernels are taken as compiled
    tables = tmp_path / "tables"
    hold = f"build={HOLD_S},compare=2,kernels=0"
    with ServeProcess(tmp_path, tables, hold=hold) as server:
        server.wait_for(lambda: server.marks("build") >= 1)  # the first warm-up table
        assert _health(server)["status"] == "starting"
        page = browser.new_page()
        page.set_default_timeout(60_000)
        page.goto(server.base + "/")
        page.evaluate("window.openedOnce = true")  # gone if the page were reloaded
        page.wait_for_selector("#startup:not([hidden])")
        text = page.inner_text("#startup")
        assert "warming up" in text and "building the direction tables" in text, text
        assert re.search(r"step 0/\d+, table sphere \(\d+\.\d s so far\)", text), text
        assert page.is_disabled("#compare")
        # the page asks again by itself: the step count moves on while it stays open
        page.wait_for_function(
            "() => /step [1-9]\\d*\\/\\d+, table blob/"
            ".test(document.querySelector('#startup-text').textContent)")
        assert "undefined" not in page.inner_text("body")
        assert page.is_hidden("#error")
        # ready: Compare enabled, the progress gone, the same page (no reload)
        page.wait_for_selector("#compare:not([disabled])")
        assert _health(server)["status"] == "ok"
        assert page.evaluate("window.openedOnce === true")
        assert page.is_hidden("#startup")
        # no surface preselected: the compare uses the service's choice for the pair
        assert page.locator('input[name="surface"]:checked').count() == 0
        assert page.is_visible("#surfaces-default")
        # tables still being built in the background are labelled with their state
        states = {s["name"]: s["state"] for s in server.get("/v1/surfaces").json()}
        assert states["surface2"] == "ready"
        assert set(states.values()) - {"ready"}, states  # the background builds are held
        page.click("#compare")
        # the compare is held 2 s in its worker: the page says what it is doing, and for how
        # long, from GET /v1/jobs/{job}
        page.wait_for_function(
            "() => /comparing… preparing the reference \\(\\d+\\.\\d s\\)/"
            ".test(document.querySelector('#status').textContent)")
        # (on a cold numba cache the first compare compiles its kernels: minutes on 2 cores)
        page.wait_for_selector('#metric-table tbody tr[data-metric="rmse"]', timeout=300_000)
        rmse = page.inner_text('#metric-table tbody tr[data-metric="rmse"] td:nth-child(2)')
        assert float(rmse) > 0
        assert page.inner_text("#status").startswith("done in ")
        # the pair is isotropic: the service chose waves-iso, and the page says so and why
        assert "waves-iso" in page.inner_text("#surface-choice")
        assert "isotropic" in page.inner_text("#surface-choice .reason")
        assert page.is_hidden("#error")
        assert "undefined" not in page.inner_text("body")
        assert page.evaluate("window.openedOnce === true")


@pytest.mark.slow
def test_surfaces_answers_during_a_held_build(tmp_path):
    tables = tmp_path / "tables"
    with ServeProcess(tmp_path, tables, hold="build=30,kernels=0") as server:
        server.wait_for(lambda: server.marks("build") >= 1)  # sphere's build, held 30 s
        t0 = time.monotonic()
        r = server.get("/v1/surfaces", timeout=5)
        took = time.monotonic() - t0
        assert r.status_code == 200, r.text
        assert took < 1.0, took
        items = {s["name"]: s for s in r.json()}
        health = _health(server)
        assert health["status"] == "starting"
        assert set(items) == set(health["tables"]["available"])
        assert items["sphere"]["state"] == "building"  # the warm-up's first table
        assert {s["state"] for n, s in items.items() if n != "sphere"} == {"pending"}
        for s in items.values():  # no figures until ready; the size it is built at
            assert s["coverage_4d"] is None and s["content_digest"] is None
            assert s["resolution"] == [160, 120]
            assert s["table_url"] == f"/v1/tables/{s['name']}"
        # documented: the state in the response model, and a ready table's figures
        schema = server.get("/openapi.json").json()["components"]["schemas"]["SurfaceInfo"]
        assert set(schema["properties"]["state"]["enum"]) == {
            "ready", "building", "pending", "missing"}
        assert "state" in schema["properties"] and "coverage_4d" in schema["properties"]


@pytest.mark.slow
def test_surfaces_lists_ready_tables_while_the_next_builds(tmp_path):
    tables = tmp_path / "tables"
    with ServeProcess(tmp_path, tables, hold="build=1.5,kernels=0") as server:
        server.wait_for(lambda: server.marks("build") >= 2)  # sphere built, blob held
        t0 = time.monotonic()
        items = {s["name"]: s for s in server.get("/v1/surfaces").json()}
        assert time.monotonic() - t0 < 1.0
        assert items["sphere"]["state"] == "ready"
        assert 0 < items["sphere"]["coverage_4d"] < 1
        assert items["sphere"]["content_digest"]
        assert items["blob"]["state"] == "building"
        assert items["surface2"]["state"] == "pending"


@pytest.mark.slow
def test_job_progress_names_the_table_a_compare_waits_for(tmp_path):
    # no warm-up and no table: the compare builds surface2 itself (named: this is about the
    # progress, not the default surface), that build held 3 s
    tables = tmp_path / "tables"
    with ServeProcess(tmp_path, tables, "--no-warmup", hold="build=3") as server:
        server.wait_for(lambda: _health(server).get("status") == "ok")
        answer = {}

        def post():
            answer["r"] = httpx.post(f"{server.base}/v1/compare?job=test-job-1", timeout=60,
                                     json={"reference": GGX_A, "test": GGX_B,
                                           "surfaces": ["surface2"]})

        thread = threading.Thread(target=post)
        thread.start()
        server.wait_for(lambda: server.marks("build") >= 1)
        p = server.get("/v1/jobs/test-job-1").json()
        assert p["phase"] == "table" and p["surface"] == "surface2", p
        assert p["step"] == 1 and p["steps"] == 1 and p["elapsed_s"] > 0, p
        thread.join(60)
        assert answer["r"].status_code == 200, answer["r"].text
        done = server.get("/v1/jobs/test-job-1").json()
        assert done["phase"] == "done" and done["elapsed_s"] >= 3.0, done
        assert server.get("/v1/jobs/never-named").status_code == 404


@pytest.mark.slow
@needs_chromium
@pytest.mark.parametrize("path, rendered", [
    ("/docs", ".opblock-summary-path"),    # Swagger UI's operations list
    ("/redoc", "[data-section-id]"),        # ReDoc's sections
])
def test_docs_render_without_network(http_settings, browser, path, rendered):
    from brdfdiff.http import create_app

    with serve_in_thread(create_app(http_settings)) as base:
        page = browser.new_page()
        page.set_default_timeout(30_000)
        asked, refused = [], []

        def route(r):
            url = r.request.url
            asked.append(url)
            if url.startswith("http://127.0.0.1:"):
                r.continue_()
            else:
                refused.append(url)
                r.abort()

        page.route("**/*", route)
        page.goto(base + path)
        page.wait_for_selector(rendered, state="visible")
        page.wait_for_load_state("networkidle")
        assert not refused, refused
        assert any(u.endswith(".js") for u in asked), asked  # its script came from us
        if path == "/docs":
            ops = page.locator(".opblock-summary-path").all_inner_texts()
            assert "/v1/compare" in ops and "/v1/surfaces" in ops, ops
