"""The pixel viewer in headless Chromium (Playwright) against a real uvicorn server.

Pointing at a pixel reads the table's own arrays and the result's values, sent once as array
packs (``brdfdiff.http.routers.pixels``); these tests check the numbers shown against the
tables read in Python, that hovering sends no request, flip / wipe / zoom, the blind-spot cell
marks, a view of a stack, and the script time of one pointer move on a 1280x960 table.

``BRDFDIFF_WRITE_SCREENSHOT=1`` also writes the screenshot to ``docs/viewer.png``.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import httpx
import numpy as np
import pytest
from _http_support import CHROMIUM, NO_CHROMIUM, SMALL, chromium, serve_in_thread, watched_page

pytestmark = [pytest.mark.slow, pytest.mark.skipif(CHROMIUM is None, reason=NO_CHROMIUM)]
BIG = (1280, 960)
REPO = Path(__file__).resolve().parents[3]
#: Readout keys and the table dataset each shows.
ANGLES = {"theta_i": "theta_i", "phi_i": "phi_i", "theta_o": "theta_v", "phi_o": "phi_v"}


@pytest.fixture(scope="module")
def store(http_tables, tmp_path_factory):
    """The shared small tables, plus a 1280x960 sphere built here (in memory for the server:
    the shared table directory is only read)."""
    from brdfdiff.table_store import TableStore

    big = TableStore(tmp_path_factory.mktemp("big-table")).get("sphere", BIG)
    store = TableStore(http_tables)
    store.add("sphere", big, BIG)
    return store


@pytest.fixture(scope="module")
def server_url(http_settings, store):
    from brdfdiff.http import create_app

    with serve_in_thread(create_app(http_settings, store=store)) as base:
        yield base


@pytest.fixture(scope="module")
def browser():
    with chromium() as b:
        yield b


@pytest.fixture
def page(browser):
    with watched_page(browser, 1400, 1000) as pg:
        yield pg


# ------------------------------------------------------------------------ helpers
def run_compare(page, server_url, surfaces=("surface2",), resolution=None, maps=None,
                test_alpha_y=None):
    page.goto(server_url + "/")
    page.wait_for_selector("#compare:not([disabled])")
    for box in page.locator('input[name="surface"]').all():
        box.set_checked(box.get_attribute("value") in surfaces)
    if maps is not None:
        for box in page.locator('input[name="map"]').all():
            box.set_checked(box.get_attribute("value") in maps)
    if resolution:
        page.select_option("#resolution", f"{resolution[0]}x{resolution[1]}")
    if test_alpha_y is not None:  # an anisotropic test BRDF: the 4D blind-spot domain
        page.fill("#test-alpha_y", str(test_alpha_y))
    page.click("#compare")
    page.wait_for_selector('#viewer[data-ready="1"]')
    assert page.is_hidden("#error")
    return page.evaluate("brdfViewer.state.doc")


def viewer_ready(page):
    page.wait_for_selector('#viewer[data-ready="1"]')


def to_panels(page):
    page.evaluate("document.querySelector('#viewer .panels').scrollIntoView()")


def hover(page, x, y, panel=0):
    pt = page.evaluate("([p, x, y]) => brdfViewer.clientPoint(p, x, y)", [panel, x, y])
    page.mouse.move(pt["x"], pt["y"])


def read(page) -> dict:
    return page.evaluate(
        "() => Object.fromEntries([...document.querySelectorAll('#readout [data-key]')]"
        ".map(td => [td.dataset.key, td.textContent]))")


def degrees(text: str) -> float:
    return float(text.rstrip("°"))


def lit_pixels(table, count, seed=0):
    """(x, y) of ``count`` lit pixels of a table view, drawn at random."""
    ys, xs = np.nonzero(table.data["mask"] == 1)
    pick = np.random.default_rng(seed).choice(len(xs), size=min(count, len(xs)), replace=False)
    return [(int(xs[k]), int(ys[k])) for k in pick]


def nearest_lit(table, fx, fy):
    """The lit pixel nearest to the fraction (fx, fy) of the image."""
    ys, xs = np.nonzero(table.data["mask"] == 1)
    k = np.argmin((xs - fx * table.width) ** 2 + (ys - fy * table.height) ** 2)
    return int(xs[k]), int(ys[k])


def result_image(server_url, doc, name, surface):
    """A render or map of the result as the image route sends it (float EXR)."""
    from brdfdiff.imageio import read_exr

    r = httpx.get(f"{server_url}/v1/results/{doc['id']}/{name}.exr",
                  params={"surface": surface}, timeout=30)
    assert r.status_code == 200, r.text
    path = Path(os.environ.get("TMPDIR", "/tmp")) / f"viewer-{doc['id']}-{name}.exr"
    path.write_bytes(r.content)
    try:
        return read_exr(path)
    finally:
        path.unlink()


def check_readout(page, table, pixels, images=None, view=0):
    """Hover each pixel; the angles shown are the table's (within 0.01 degrees), the RGB and
    ΔE2000 values the result's (to the 4 digits shown)."""
    for x, y in pixels:
        hover(page, x, y)
        shown = read(page)
        assert shown["pixel"].split(" (")[0] == f"{x}, {y}", shown
        assert shown["mask"] == "lit"
        for key, dataset in ANGLES.items():
            expected = float(np.degrees(np.float64(table.data[dataset][y, x])))
            assert abs(degrees(shown[key]) - expected) <= 0.01, (key, x, y, shown[key])
        if images is not None:
            h = table.height
            for key, name in (("reference_rgb", "reference"), ("test_rgb", "test")):
                got = [float(v) for v in shown[key].split()]
                want = images[name][view * h + y, x, :3]
                np.testing.assert_allclose(got, want, rtol=1e-3, atol=1e-12)
            de = images["delta_e2000"][view * h + y, x]
            de = de[0] if np.ndim(de) else de
            assert float(shown["delta_e2000"]) == pytest.approx(float(de), rel=1e-3, abs=1e-6)


# -------------------------------------------------------------------------- tests
def test_hover_reads_the_tables_arrays_without_a_request(page, server_url, store, tmp_path):
    doc = run_compare(page, server_url)
    table = store.get("surface2", SMALL)
    assert doc["surfaces"]["surface2"]["table"]["content_digest"] == table.digest
    images = {n: result_image(server_url, doc, n, "surface2")
              for n in ("reference", "test", "delta_e2000")}
    to_panels(page)
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    pixels = lit_pixels(table, 12)
    check_readout(page, table, pixels[:6], images)
    # the same pixel read from the test and the map panels
    for panel in (1, 2):
        x, y = pixels[6]
        hover(page, x, y, panel)
        assert read(page)["pixel"] == f"{x}, {y}"
    # the background has no directions
    ys, xs = np.nonzero(table.data["mask"] == 0)
    if len(xs):
        hover(page, int(xs[0]), int(ys[0]))
        shown = read(page)
        assert shown["mask"] == "background" and shown["theta_i"] == "–"
    # zoom in (keys and buttons) and pan: the readout follows the pixel under the pointer
    page.keyboard.press("+")
    page.keyboard.press("+")
    assert page.evaluate("brdfViewer.state.zoom") == pytest.approx(2.25)
    page.click("#zoom-in")
    assert page.evaluate("brdfViewer.state.zoom") == pytest.approx(3.375)
    page.keyboard.press("ArrowLeft")
    cx, cy = page.evaluate("[brdfViewer.state.cx, brdfViewer.state.cy]")
    assert cx < table.width / 2
    # lit pixels in the zoomed window
    half_w, half_h = table.width / 2 / 3.375, table.height / 2 / 3.375
    near = [(x, y) for x, y in lit_pixels(table, 2000, seed=1)
            if abs(x + 0.5 - cx) < half_w - 1 and abs(y + 0.5 - cy) < half_h - 1]
    assert near
    check_readout(page, table, near[:3], images)
    hover(page, *near[0], panel=2)
    assert read(page)["pixel"] == f"{near[0][0]}, {near[0][1]}"
    # one screen scale for every panel: a pixel is 3.375 times its fitted size
    step = page.evaluate("brdfViewer.clientPoint(2, 10, 10).x - brdfViewer.clientPoint(2, 9, 10).x")
    assert step == pytest.approx(3.375 * page.evaluate(
        "document.querySelector('#viewer .frame').getBoundingClientRect().width") / table.width)
    page.keyboard.press("0")
    assert page.evaluate("brdfViewer.state.zoom") == 1
    check_readout(page, table, pixels[7:], images)
    assert requests == [], f"hovering sent requests: {requests}"

    # the screenshot: a pinned pixel (its cell marked) and the readout of another one; the
    # viewer with its metric table, readout, histogram and blind-spot cells needs 1300 px
    page.set_viewport_size({"width": 1400, "height": 1300})
    pin, point = (nearest_lit(table, 0.42, 0.62), nearest_lit(table, 0.56, 0.47))
    pt = page.evaluate("([x, y]) => brdfViewer.clientPoint(0, x, y)", list(pin))
    page.mouse.click(pt["x"], pt["y"])
    assert page.get_attribute("#cell-mark", "data-cell")
    # the whole viewer in the viewport (a screenshot that scrolls would move the pointer off)
    page.evaluate("document.querySelector('#viewer').scrollIntoView()")
    hover(page, point[0] + 3, point[1])
    hover(page, *point)
    assert read(page)["pixel"] == f"{point[0]}, {point[1]}"
    box = page.evaluate(
        "(() => { const r = document.querySelector('#viewer').getBoundingClientRect();"
        " return {x: Math.max(0, r.left - 12), y: Math.max(0, r.top - 8),"
        " width: r.width + 24, height: r.height + 16}; })()")
    assert box["y"] + box["height"] <= 1300, box
    shot_path = tmp_path / "viewer.png"
    page.screenshot(path=str(shot_path), clip=box)
    assert shot_path.stat().st_size > 10_000
    if os.environ.get("BRDFDIFF_WRITE_SCREENSHOT") == "1":
        target = REPO / "docs" / "viewer.png"
        tmp = target.with_name(".viewer.png.tmp")
        shutil.copyfile(shot_path, tmp)
        os.replace(tmp, target)


def test_flip_and_wipe(page, server_url):
    run_compare(page, server_url, maps=["delta_e2000"])
    to_panels(page)

    def pixels(panel, left):
        # the colours drawn in a strip of a panel (left or right half), as a list
        return page.evaluate(
            "([k, left]) => { const c = document.querySelectorAll('#viewer .frame canvas')[k];"
            " const w = c.width, h = c.height;"
            " const x = left ? Math.floor(w * 0.1) : Math.floor(w * 0.6);"
            " const d = c.getContext('2d').getImageData(x, 0, Math.floor(w * 0.3), h).data;"
            " return Array.from(d); }",
            [panel, left])

    assert page.inner_text("#compare-caption") == "wipe: reference | test"
    # wiping: the right half is the test, the left half the reference (they differ there)
    assert pixels(0, False) == pixels(1, False)
    assert pixels(0, True) != pixels(1, True)
    page.keyboard.press("w")
    assert page.inner_text("#compare-caption") == "reference"
    assert not page.is_checked("#wipe-on")
    assert pixels(0, False) != pixels(1, False)
    page.keyboard.press("f")
    assert page.inner_text("#compare-caption") == "test (flipped)"
    assert pixels(0, False) == pixels(1, False) and pixels(0, True) == pixels(1, True)
    page.click("#flip")
    assert page.inner_text("#compare-caption") == "reference"
    # the slider moves the wipe and turns it on
    page.fill("#wipe", "20")
    assert page.evaluate("brdfViewer.state.wipePos") == pytest.approx(0.2)
    assert page.is_checked("#wipe-on")
    assert page.inner_text("#compare-caption") == "wipe: reference | test"
    # drag pans every panel, the wheel zooms about the pointer; a drag pins nothing
    w = page.evaluate("brdfViewer.state.W")
    box = page.locator("#viewer .frame").nth(1).bounding_box()
    s = box["width"] / w
    # whole CSS pixels: a wheel event's clientX is an integer
    x0, y0 = round(box["x"] + box["width"] / 2), round(box["y"] + box["height"] / 2)
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move(x0 + 60, y0, steps=6)
    page.mouse.up()
    assert page.evaluate("brdfViewer.state.cx") == pytest.approx(w / 2 - 60 / s, abs=0.01)
    assert page.evaluate("brdfViewer.state.pinned") is None
    # the image point under the pointer, from the pixel centres' screen positions
    under = ("([x]) => { const a = brdfViewer.clientPoint(1, 0, 0),"
             " b = brdfViewer.clientPoint(1, 1, 0); return (x - a.x) / (b.x - a.x) + 0.5; }")
    before = page.evaluate(under, [x0 + 60])
    page.mouse.wheel(0, -400)
    page.wait_for_function("brdfViewer.state.zoom > 1.5")
    assert page.evaluate(under, [x0 + 60]) == pytest.approx(before, abs=0.01)
    page.keyboard.press("0")
    assert page.evaluate("[brdfViewer.state.zoom, brdfViewer.state.cx]") == [1, w / 2]
    keys = page.inner_text(".keys")
    for key in ("F", "W", "+", "−", "0"):
        assert key in keys


def test_half_difference_angles_and_cells_match_python(page, server_url, store):
    from brdfdiff.brdf.measured.merl import _half_diff_to_io
    from brdfdiff.precompute.coverage import half_diff_angles, iso_bins, onion_bins, to_onion

    run_compare(page, server_url)
    table = store.get("surface2", SMALL)
    lit = table.data["mask"] == 1
    angles = [table.data[k][lit][:400].astype(np.float64) for k in ANGLES.values()]
    js = page.evaluate(
        "([ti, pi, to, po]) => ti.map((_, k) => {"
        " const h = brdfViewer.halfDiff(ti[k], pi[k], to[k], po[k]);"
        " return [h.theta_h, h.theta_d, h.phi_d, h.phi_h,"
        "         ...brdfViewer.cellOf('4d', ti[k], pi[k], to[k], po[k]),"
        "         ...brdfViewer.cellOf('isotropic', ti[k], pi[k], to[k], po[k])]; })",
        [a.tolist() for a in angles])
    js = np.asarray(js)
    th, td = half_diff_angles(*angles)
    np.testing.assert_allclose(js[:, 0], th, atol=1e-9)
    np.testing.assert_allclose(js[:, 1], td, atol=1e-9)
    # phi_d: the MERL inverse mapping (phi_h = 0) gives back theta_i, theta_o and phi_i - phi_o
    ti, pi_, to, po = _half_diff_to_io(js[:, 0], js[:, 1], js[:, 2])
    np.testing.assert_allclose(ti, angles[0], atol=1e-7)
    np.testing.assert_allclose(to, angles[2], atol=1e-7)
    dphi = np.angle(np.exp(1j * ((angles[1] - angles[3]) - (pi_ - po))))
    np.testing.assert_allclose(dphi, 0, atol=1e-6)
    dphi_h = np.angle(np.exp(1j * (angles[1] - (pi_ + js[:, 3]))))
    np.testing.assert_allclose(dphi_h, 0, atol=1e-6)
    # the cells of brdfdiff.precompute.coverage
    a_i, b_i = to_onion(angles[0], angles[1])
    a_o, b_o = to_onion(angles[2], angles[3])
    onion = np.stack([onion_bins(b_i), onion_bins(a_i), onion_bins(b_o), onion_bins(a_o)], 1)
    np.testing.assert_array_equal(js[:, 4:8], onion)
    flat = iso_bins(*angles)
    np.testing.assert_array_equal(js[:, 8:11], np.stack(np.unravel_index(flat, (13,) * 3), 1))


@pytest.mark.parametrize("domain", ["isotropic", "4d"])
def test_click_marks_the_cell_and_unseen_cells_list_their_angles(page, server_url, store,
                                                                 domain):
    from brdfdiff.http.routers.pixels import unpack_arrays
    from brdfdiff.precompute.coverage import iso_bins, onion_bins, to_onion

    doc = run_compare(page, server_url, maps=["delta_e2000"],
                      test_alpha_y=0.6 if domain == "4d" else None)
    assert doc["surfaces"]["surface2"]["blind_spot"]["domain"] == domain
    table = store.get("surface2", SMALL)
    to_panels(page)
    x, y = lit_pixels(table, 1, seed=3)[0]
    pt = page.evaluate("([x, y]) => brdfViewer.clientPoint(1, x, y)", [x, y])
    page.mouse.click(pt["x"], pt["y"])
    a = [table.data[k][y, x:x + 1].astype(np.float64) for k in ANGLES.values()]
    if domain == "4d":
        a_i, b_i = to_onion(a[0], a[1])
        a_o, b_o = to_onion(a[2], a[3])
        cell = [int(onion_bins(v).reshape(-1)[0]) for v in (b_i, a_i, b_o, a_o)]
    else:
        cell = [int(v) for v in np.unravel_index(int(iso_bins(*a)[0]), (13,) * 3)]
    assert page.get_attribute("#cell-mark", "data-cell") == ",".join(map(str, cell))
    text = page.inner_text("#cell-mark")
    assert f"pixel {x}, {y}" in text and "seen by this surface" in text
    # the pixel is lit, so its cell is seen
    assert "unseen" not in text

    # an unseen cell with a difference: its angles, from the cell edges of the report
    r = httpx.get(f"{server_url}/v1/results/{doc['id']}/cells", timeout=30)
    assert r.status_code == 200 and r.headers["content-type"] == "application/octet-stream"
    header, arrays = unpack_arrays(r.content)
    assert header["domain"] == domain
    seen, diff = arrays["seen"].astype(bool), arrays["difference"]
    exists = np.ones(seen.shape, bool)
    if domain == "isotropic":
        lo, hi = np.indices(seen.shape)[:2]
        exists = lo <= hi
    candidates = np.argwhere(~seen & exists & (diff > 0))
    assert len(candidates)
    idx = [int(v) for v in candidates[len(candidates) // 2]]
    page.evaluate("document.querySelector('#cell-canvas').scrollIntoView()")
    pt = page.evaluate("(idx) => brdfViewer.cellPoint(idx)", idx)
    page.mouse.move(pt["x"], pt["y"])
    assert page.get_attribute("#cell-info", "data-cell") == ",".join(map(str, idx))
    assert page.get_attribute("#cell-info", "data-state") == "unseen"
    ranges = json.loads(page.get_attribute("#cell-info", "data-ranges"))
    for k, axis in enumerate(header["axes"]):
        edges = header["edges_deg"][axis]
        assert ranges[axis] == pytest.approx([edges[idx[k]], edges[idx[k] + 1]])
    info = page.inner_text("#cell-info")
    assert info.startswith("unseen cell")
    if domain == "4d":
        assert "β_i" in info and "α_o" in info and "θi" in info
        # theta range of the box: the extreme corners of its directions
        from brdfdiff.precompute.coverage import from_onion

        al = np.radians(np.linspace(*ranges["alpha_i"], 41))
        be = np.radians(np.linspace(*ranges["beta_i"], 41))
        theta, _ = from_onion(*np.meshgrid(al, be))
        assert np.degrees(theta).min() == pytest.approx(ranges["theta_i"][0], abs=1e-6)
        assert np.degrees(theta).max() == pytest.approx(ranges["theta_i"][1], abs=1e-6)
    else:
        assert "θ_lo" in info and "|φi − φo|" in info


def test_a_view_of_a_stack(page, server_url, store):
    name = "surface2-stack2"
    doc = run_compare(page, server_url, surfaces=(name,), maps=["delta_e2000"])
    stack = store.get(name, SMALL)
    assert doc["surfaces"][name]["table"]["views"] == 2
    assert page.is_visible("#viewer-view")
    page.select_option("#viewer-view", "1")
    viewer_ready(page)
    images = {n: result_image(server_url, doc, n, name)
              for n in ("reference", "test", "delta_e2000")}
    to_panels(page)
    view = stack.views[1]
    assert not np.array_equal(view.data["theta_v"], stack.views[0].data["theta_v"],
                              equal_nan=True)
    check_readout(page, view, lit_pixels(view, 5), images, view=1)
    assert read(page)["pixel"].endswith("(view 2)")
    page.keyboard.press("v")  # next view: back to the first
    viewer_ready(page)
    assert page.evaluate("brdfViewer.state.view") == 0
    to_panels(page)
    check_readout(page, stack.views[0], lit_pixels(stack.views[0], 3), images, view=0)


def test_hover_script_time_at_1280x960(page, server_url, store):
    doc = run_compare(page, server_url, surfaces=("sphere",), resolution=BIG,
                      maps=["delta_e2000"])
    assert doc["surfaces"]["sphere"]["table"]["width"] == BIG[0]
    table = store.get("sphere", BIG)
    to_panels(page)
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    page.evaluate("window.__hoverTimings.length = 0")
    pixels = lit_pixels(table, 40, seed=7)
    for x, y in pixels:
        hover(page, x, y)
    timings = page.evaluate("window.__hoverTimings")
    assert len(timings) == len(pixels)
    print(f"\nhover script time at {BIG[0]}x{BIG[1]} over {len(timings)} moves: "
          f"median {np.median(timings):.3f} ms, max {max(timings):.3f} ms")
    assert max(timings) <= 16.0
    check_readout(page, table, pixels[:3])
    assert requests == []
    # the arrays came once: the pack of the table view and of the result view
    sizes = page.evaluate(
        "performance.getEntriesByType('resource').filter(e => e.name.includes('/pixels'))"
        ".map(e => [e.name, e.decodedBodySize])")
    assert len(sizes) == 2, sizes
    assert sum(s for _, s in sizes) > 17 * BIG[0] * BIG[1]
