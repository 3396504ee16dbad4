"""The web viewer in headless Chromium (Playwright): compare two materials end to end."""

from __future__ import annotations

import os

import pytest
from _http_support import CHROMIUM, CHROMIUM_ARGS, NO_CHROMIUM, serve_in_thread

pytestmark = [pytest.mark.slow, pytest.mark.skipif(CHROMIUM is None, reason=NO_CHROMIUM)]
ARGS = CHROMIUM_ARGS


@pytest.fixture(scope="module")
def server_url(http_settings):
    from brdfdiff.http import create_app

    with serve_in_thread(create_app(http_settings)) as base:
        yield base


@pytest.fixture(scope="module")
def page(server_url):
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            pg = browser.new_page()
            pg.set_default_timeout(30_000)
            yield pg
        finally:
            browser.close()


def test_viewer_compares_two_materials(page, server_url):
    page.goto(server_url + "/")
    page.wait_for_selector("#compare:not([disabled])")
    # the forms come from /v1/models: switch the test BRDF to Beckmann and set its roughness
    page.select_option("#test-model", "beckmann")
    page.wait_for_selector("#test-alpha_x")
    page.fill("#test-alpha_x", "0.4")
    page.fill("#test-alpha_y", "0.4")
    # none is preselected (the service's choice); this test is about surface2's report
    assert page.locator('input[name="surface"]:checked').count() == 0
    page.check("#surface-surface2")
    page.click("#compare")
    page.wait_for_selector('#metric-table tbody tr[data-metric="rmse"]')
    header = page.inner_text("#metric-table thead")
    assert "surface2" in header
    rows = page.locator("#metric-table tbody tr").count()
    assert rows >= 5
    rmse = page.inner_text('#metric-table tbody tr[data-metric="rmse"] td:nth-child(2)')
    assert float(rmse) > 0
    page.wait_for_function(
        "() => { const i = document.querySelector('img.map[alt=\"surface2 flip\"]');"
        " return i && i.complete && i.naturalWidth > 0; }")
    page.wait_for_function(
        "() => [...document.querySelectorAll('img.render')]"
        ".every(i => i.complete && i.naturalWidth > 0)")
    assert page.locator("img.map").count() == 4
    assert page.is_hidden("#error")
    # the blind-spot report: its share in words, the warning below 50 %, and its picture
    summary = page.inner_text('.blind-spot[data-surface="surface2"] .blind-spot-summary')
    pct = float(summary.split("sees ")[1].split(" %")[0])
    assert 0 < pct < 100
    # both materials are isotropic (alpha_x = alpha_y): the report counts the isotropic domain
    assert "the isotropic domain (1,183 cells" in summary, summary
    warned = page.locator('.blind-spot[data-surface="surface2"] .blind-spot-warning').count()
    assert warned == (1 if pct < 50 else 0)
    if warned:
        assert "most of this difference lies where the surface does not look" in \
            page.inner_text(".blind-spot-warning")
    page.wait_for_function(
        "() => { const i = document.querySelector('img.blind-spot-image');"
        " return i && i.complete && i.naturalWidth > 600; }")
    shots = os.environ.get("BRDFDIFF_SCREENSHOTS")  # a directory: keep a picture to look at
    if shots:
        page.screenshot(path=os.path.join(shots, "viewer-blind-spot.png"), full_page=True)


def test_no_surface_ticked_shows_the_chosen_surface_and_why(page, server_url):
    """With no surface ticked the request names none; the service picks the surface that sees
    most of the pair (both GGX sides isotropic: waves-iso), and the result says which and why
    (reproducibility.surface_choice)."""
    page.goto(server_url + "/")
    page.wait_for_selector("#compare:not([disabled])")
    assert page.locator('input[name="surface"]').count() > 1
    assert page.locator('input[name="surface"]:checked').count() == 0
    note = page.inner_text("#surfaces-default")
    assert page.is_visible("#surfaces-default")
    assert note == "none ticked: the surface that sees most of this pair (chosen by the service)"
    with page.expect_request(lambda r: "/v1/compare" in r.url and r.method == "POST") as req:
        page.click("#compare")
    body = req.value.post_data_json
    assert "surfaces" not in body and body["metrics"], body
    page.wait_for_selector('#metric-table tbody tr[data-metric="rmse"]')
    assert page.is_hidden("#error")
    doc = page.evaluate("brdfViewer.state.doc")
    choice = doc["reproducibility"]["surface_choice"]
    assert choice["chosen"] == "default" and choice["surfaces"] == ["waves-iso"], choice
    assert choice["domain"] == "isotropic"
    assert list(doc["surfaces"]) == ["waves-iso"]
    assert "waves-iso" in page.inner_text("#metric-table thead")
    assert page.is_visible("#surface-choice")
    assert page.inner_text("#surface-choice .chosen") == "waves-iso"
    shown = page.inner_text("#surface-choice")
    assert shown.startswith("Surface chosen by the service: waves-iso")
    assert choice["reason"] in shown and "isotropic" in shown
    assert "(chosen by the service)" in page.inner_text("#setup-summary")
    # ticking a surface names it, and the note of the service's choice goes away
    page.click("#setup-summary")
    page.check("#surface-surface2")
    page.click("#compare")
    page.wait_for_function(
        "() => brdfViewer.state.doc && 'surface2' in brdfViewer.state.doc.surfaces")
    assert page.is_hidden("#surface-choice")
    assert page.evaluate("brdfViewer.state.doc.reproducibility.surface_choice.chosen") == "named"


def test_viewer_shows_errors_in_words(page, server_url):
    page.goto(server_url + "/")
    page.wait_for_selector("#compare:not([disabled])")
    page.fill("#reference-alpha_x", "5")
    page.click("#compare")
    page.wait_for_selector("#error:not([hidden])")
    text = page.inner_text("#error")
    assert "Invalid input" in text and "reference: params.alpha_x" in text
