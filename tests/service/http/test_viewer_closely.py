"""Looking closely in the viewer (headless Chromium, a real uvicorn on loopback): exposure and
tone curves, f_r in the readout, pixel-exact zoom, the histogram, and the layout at 1440x900
and 900 px wide.  Every number shown is checked against numpy on the arrays of the same
array-pack endpoints the page reads.

``BRDFDIFF_SCREENSHOTS=DIR`` keeps the layout screenshots in DIR (else the test's tmp dir).
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import httpx
import numpy as np
import pytest
from _http_support import CHROMIUM, NO_CHROMIUM, SMALL, chromium, serve_in_thread, watched_page

pytestmark = [pytest.mark.slow, pytest.mark.skipif(CHROMIUM is None, reason=NO_CHROMIUM)]
LAPTOP = (640, 480)
#: The page's tone curves (service/web/viewer.js), before the sRGB encoding.
CURVES = {
    "clip": lambda x: np.clip(x, 0, 1),
    "aces": lambda x: np.clip(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0, 1),
    "reinhard": lambda x: np.minimum(x * (1 + x / 16) / (1 + x), 1),
    "log": lambda x: np.minimum(np.log2(1 + x) / np.log2(17), 1),
}


@pytest.fixture(scope="module")
def server_url(http_settings, http_tables, tmp_path_factory):
    from brdfdiff.http import create_app
    from brdfdiff.table_store import TableStore

    store = TableStore(http_tables)  # the shared tables are only read: 640x480 built aside
    store.add("surface2", TableStore(tmp_path_factory.mktemp("t")).get("surface2", LAPTOP),
              LAPTOP)
    with serve_in_thread(create_app(http_settings, store=store)) as base:
        yield base


@pytest.fixture(scope="module")
def browser():
    with chromium() as b:
        yield b


@pytest.fixture
def page(browser):
    with watched_page(browser, 1440, 900) as pg:
        yield pg


def compare(page, url, resolution=SMALL, maps=("delta_e2000",)):
    """Run the GGX pair of the page's defaults on surface2; the result's document and its
    arrays (the table pack and the result pack, merged)."""
    from brdfdiff.http.routers.pixels import unpack_arrays

    page.goto(url + "/")
    page.wait_for_selector("#compare:not([disabled])")
    page.check("#surface-surface2")  # none is preselected (the service's choice)
    for box in page.locator('input[name="map"]').all():
        box.set_checked(box.get_attribute("value") in maps)
    page.select_option("#resolution", f"{resolution[0]}x{resolution[1]}")
    page.click("#compare")
    page.wait_for_selector('#viewer[data-ready="1"]')
    doc = page.evaluate("brdfViewer.state.doc")
    res = f"{resolution[0]}x{resolution[1]}"
    header, arrays = unpack_arrays(httpx.get(f"{url}/v1/results/{doc['id']}/pixels",
                                             timeout=30).content)
    _, table = unpack_arrays(httpx.get(f"{url}/v1/tables/surface2/pixels?resolution={res}",
                                       timeout=30).content)
    return doc, header, {**table, **{k: v.astype(np.float64) for k, v in arrays.items()}}


def luminance(rgb):
    return 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]


def lit_pixels(a, count, seed=0):
    ys, xs = np.nonzero(a["mask"] == 1)
    pick = np.random.default_rng(seed).choice(len(xs), size=count, replace=False)
    return [(int(xs[k]), int(ys[k])) for k in pick]


def screen(page):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def test_exposure_and_tone_curves_match_numpy(page, server_url):
    _, _, a = compare(page, server_url)
    lit = a["mask"] == 1
    tone = page.evaluate("brdfViewer.state.tone")
    assert tone["curve"] == "clip" and tone["ev"] == 0
    assert tone["base"] == pytest.approx(np.percentile(luminance(a["reference_linear"])[lit], 99),
                                         rel=1e-9)
    before = page.evaluate("brdfViewer.renderBytes('reference')")
    page.keyboard.press("e")
    page.keyboard.press("e")
    page.keyboard.press("e")  # +1.5 EV
    for curve, ev in (("aces", 1.5), ("reinhard", 1.5), ("log", -2.0), ("clip", 3.0)):
        page.select_option("#tone", curve)
        if page.evaluate("brdfViewer.state.tone.ev") != ev:
            page.fill("#ev", str(ev))
        tone = page.evaluate("brdfViewer.state.tone")
        assert (tone["curve"], tone["ev"]) == (curve, ev)
        assert tone["k"] == pytest.approx(2.0 ** ev / tone["base"], rel=1e-12)
        for name in ("reference", "test"):
            got = np.asarray(page.evaluate(f"brdfViewer.renderBytes('{name}')"))
            got = got.reshape(SMALL[1], SMALL[0], 4)
            y = CURVES[curve](np.maximum(a[f"{name}_linear"] * tone["k"], 0))
            want = np.round(255 * np.where(y <= 0.0031308, 12.92 * y,
                                           1.055 * y ** (1 / 2.4) - 0.055))
            assert np.abs(got[..., :3] - want).max() <= 1, (curve, name)
            assert np.all(got[..., 3] == 255)
        assert got[..., :3].tolist() != np.asarray(before).reshape(got.shape)[..., :3].tolist()


def test_readout_gives_f_r_and_the_ratio(page, server_url):
    _, header, a = compare(page, server_url)
    assert header["light_intensity"] == 1.0
    page.evaluate("document.querySelector('#viewer').scrollIntoView()")
    for x, y in lit_pixels(a, 6):
        pt = page.evaluate("([x, y]) => brdfViewer.clientPoint(1, x, y)", [x, y])
        page.mouse.move(pt["x"], pt["y"])
        shown = page.evaluate("Object.fromEntries([...document.querySelectorAll("
                              "'#readout [data-key]')].map(t => [t.dataset.key, t.textContent]))")
        assert shown["pixel"] == f"{x}, {y}"
        g = np.cos(a["theta_i"][y, x].astype(np.float64)) / a["light_distance"][y, x] ** 2
        assert float(shown["light"].split("= ")[1].split()[0]) == pytest.approx(g, rel=1e-3)
        fr = {k: a[f"{k}_linear"][y, x] / g for k in ("reference", "test")}
        for key, want in (("fr_reference", fr["reference"]), ("fr_test", fr["test"]),
                          ("ratio", fr["test"] / fr["reference"])):
            got = [float(v) for v in shown[key].split()]
            np.testing.assert_allclose(got, want, rtol=1e-3, err_msg=key)


def test_zoom_steps_are_pixel_exact(page, server_url):
    compare(page, server_url)
    page.evaluate("document.querySelector('#viewer').scrollIntoView()")
    assert page.evaluate("window.devicePixelRatio") == 1  # so 1:1 is one CSS pixel too
    test = np.asarray(page.evaluate("brdfViewer.renderBytes('test')")).reshape(
        SMALL[1], SMALL[0], 4)[..., :3]
    for key, n in (("1", 1), ("2", 2), ("4", 4)):
        page.keyboard.press(key)
        assert page.evaluate("brdfViewer.state.pixelZoom") == n
        step = page.evaluate("brdfViewer.clientPoint(1, 11, 10).x - "
                             "brdfViewer.clientPoint(1, 10, 10).x")
        assert step == n
        css = page.evaluate("(() => { const c = document.querySelectorAll('#viewer .frame "
                            "canvas')[1]; return [c.width, c.getBoundingClientRect().width]; })()")
        assert css[0] == pytest.approx(css[1], abs=1e-6)  # a canvas pixel is a screen pixel
        # a block of image pixels around the centre, as the screen shows it (n x n each)
        cx, cy = (int(v) for v in page.evaluate("[brdfViewer.state.cx, brdfViewer.state.cy]"))
        x0, y0 = cx - 24 // n, cy - 16 // n
        corner = page.evaluate("([x, y]) => brdfViewer.clientPoint(1, x, y)", [x0, y0])
        sx, sy = round(corner["x"] - n / 2), round(corner["y"] - n / 2)
        want = np.repeat(np.repeat(test[y0:y0 + 32 // n, x0:x0 + 48 // n], n, 0), n, 1)
        shot = screen(page)[sy:sy + want.shape[0], sx:sx + want.shape[1]]
        np.testing.assert_array_equal(shot, want, err_msg=f"{n}:1")
    page.keyboard.press("0")
    assert page.evaluate("[brdfViewer.state.pixelZoom, brdfViewer.state.zoom]") == [None, 1]


def test_histogram_statistics_equal_numpy(page, server_url):
    _, _, a = compare(page, server_url)
    lit = a["mask"] == 1
    yr, yt = luminance(a["reference_linear"]), luminance(a["test_linear"])
    ok = lit & (yr > 0) & (yt > 0)
    ratio = np.full(yr.shape, np.nan)
    ratio[ok] = np.log2(yt[ok] / yr[ok])

    def check(values, region=None):
        st = page.evaluate("brdfViewer.updateHistogram()")
        x0, x1, y0, y1 = region or (0, SMALL[0], 0, SMALL[1])
        assert (st["x0"], st["x1"], st["y0"], st["y1"]) == (x0, x1, y0, y1)
        v = values[y0:y1, x0:x1][lit[y0:y1, x0:x1] & np.isfinite(values[y0:y1, x0:x1])]
        assert st["n"] == v.size
        want = {"mean": v.mean(), "median": np.median(v), "p95": np.percentile(v, 95),
                "max": v.max()}
        for k, w in want.items():
            assert st[k] == pytest.approx(w, rel=1e-9, abs=1e-12), k
            shown = page.inner_text(f'#hist-stats [data-stat="{k}"]')
            assert float(shown) == pytest.approx(w, rel=1e-3, abs=1e-9), k
        return st

    check(a["delta_e2000"])
    page.select_option("#viewer-map", "log2_ratio")
    page.wait_for_selector('#viewer[data-ready="1"]')
    assert page.inner_text("#map-caption").startswith("log2")
    check(ratio)
    page.evaluate("document.querySelector('#viewer').scrollIntoView()")
    page.keyboard.press("4")  # the region in view: a quarter of the panel's width in pixels
    st = page.evaluate("brdfViewer.updateHistogram()")
    fw = page.evaluate("document.querySelector('#viewer .frame').getBoundingClientRect().width")
    assert st["x1"] - st["x0"] == pytest.approx(fw / 4, abs=2)
    check(ratio, (st["x0"], st["x1"], st["y0"], st["y1"]))


def boxes(page, selectors):
    return page.evaluate("(sels) => sels.map(s => { const r = document.querySelector(s)"
                         ".getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })",
                         selectors)


def test_layout_at_1440x900_and_900_wide(page, server_url, tmp_path):
    shots = Path(os.environ.get("BRDFDIFF_SCREENSHOTS") or tmp_path)
    _, _, a = compare(page, server_url, resolution=LAPTOP, maps=("delta_e2000", "flip"))
    metrics = httpx.get(f"{server_url}/v1/metrics", timeout=30).json()["metrics"]
    direction = {m["name"]: m["direction"] for m in metrics}
    for key in ("ssim", "c_ssim", "delta_e2000_p95"):
        better = page.inner_text(f'#metric-table tr[data-metric="{key}"] td.better')
        want = direction[key.removesuffix("_p95")]
        assert better == {"lower": "↓ lower", "higher": "↑ higher"}[want], key
    assert page.inner_text('#metric-table tr[data-metric="c_ssim"] td.range') == "[0, 1]"
    assert page.is_visible("#cell-key")
    page.wait_for_timeout(200)
    assert page.evaluate("window.scrollY") == 0
    parts = ['#viewer .frame[data-panel="compare"]', '#viewer .frame[data-panel="test"]',
             '#viewer .frame[data-panel="map"]', "#metric-table"]
    for sel, (left, top, right, bottom) in zip(parts, boxes(page, parts), strict=True):
        assert 0 <= left and right <= 1440 and 0 <= top and bottom <= 900, (sel, bottom)
    x, y = lit_pixels(a, 1, seed=5)[0]
    pt = page.evaluate("([x, y]) => brdfViewer.clientPoint(0, x, y)", [x, y])
    page.mouse.move(pt["x"], pt["y"])  # a readout in the picture
    page.screenshot(path=str(shots / "viewer-1440x900.png"))

    page.set_viewport_size({"width": 900, "height": 900})
    page.wait_for_timeout(300)
    assert page.evaluate("document.documentElement.scrollWidth") <= 900
    controls = page.evaluate(
        "[...document.querySelectorAll('.viewer-controls .group')].map(g =>"
        " [...g.children].filter(c => c.offsetParent).map(c => { const r ="
        " c.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; }))")
    for group in controls:  # each group on one line: a group wraps as a whole, never inside
        assert max(b[3] for b in group) - min(b[1] for b in group) < 40, group
    flat = [b for g in controls for b in g]
    for i, p in enumerate(flat):
        assert p[2] <= 900
        for q in flat[i + 1:]:
            assert p[2] <= q[0] + 0.5 or q[2] <= p[0] + 0.5 or p[3] <= q[1] + 0.5 \
                or q[3] <= p[1] + 0.5, (p, q)
    page.select_option("#viewer-map", "log2_ratio")
    page.wait_for_selector('#viewer[data-ready="1"]')
    page.select_option("#tone", "aces")
    page.screenshot(path=str(shots / "viewer-900.png"))
    print(f"\nscreenshots: {shots / 'viewer-1440x900.png'}, {shots / 'viewer-900.png'}")
