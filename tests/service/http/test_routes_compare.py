"""The compare router: POST /v1/compare (JSON and multipart bodies, limits) and the kept results."""

from __future__ import annotations

import asyncio
import io
import json

import numpy as np
import pytest
from _http_support import GGX_A, GGX_B, SMALL, compare_request, make_client
from _http_support import error_detail as _detail
from PIL import Image

W, H = SMALL
#: These tests are about the router (results, images, options, uploads), not the default
#: surface: they name the paper's surface2 (the default per pair is test_surface_choice's).
PAPER = ["surface2"]


def _compare(client, **extra):
    """POST /v1/compare of the GGX pair on surface2 unless ``extra`` names surfaces."""
    return compare_request(client, **{"surfaces": PAPER, **extra})


@pytest.fixture(scope="module")
def result(client):
    r = _compare(client, maps=["delta_e2000", "ssim", "flip", "abs_diff"],
                 surfaces=["surface2", "sphere"])
    assert r.status_code == 200, r.text
    return r.json()


# ------------------------------------------------------------------------------ compare
def test_compare_matches_engine(client, result, http_tables):
    from brdfdiff.brdf import parse_material
    from brdfdiff.engine import compare
    from brdfdiff.table_store import TableStore

    expected = compare(parse_material(GGX_A), parse_material(GGX_B), surfaces=["surface2"],
                       resolution=SMALL, store=TableStore(http_tables)).to_json()
    got = result["surfaces"]["surface2"]
    assert got["metrics"] == pytest.approx(expected["surfaces"]["surface2"]["metrics"])
    assert result["reference"] == expected["reference"]
    assert result["test"] == expected["test"]
    assert result["reproducibility"]["tables"]["surface2"] == \
        expected["reproducibility"]["tables"]["surface2"]
    assert set(result["surfaces"]) == {"surface2", "sphere"}
    assert result["expires_in_s"] == 900


def test_result_images(client, result):
    rid = result["id"]
    s = result["surfaces"]["sphere"]
    assert set(s["maps"]) == {"delta_e2000", "ssim", "flip", "abs_diff"}
    for url in [*s["maps"].values(), *s["renders"].values()]:
        assert url.startswith(f"/v1/results/{rid}/") and url.endswith("?surface=sphere")
        png = client.get(url)
        assert png.status_code == 200 and png.headers["content-type"] == "image/png"
        img = Image.open(io.BytesIO(png.content))
        assert img.height >= H and img.width >= W
        exr = client.get(url.replace(".png", ".exr"))
        assert exr.status_code == 200 and exr.headers["content-type"] == "image/x-exr"
        assert exr.content[:4] == b"\x76\x2f\x31\x01"  # OpenEXR magic
    # default surface = the first one of the result
    assert client.get(f"/v1/results/{rid}/reference.png").content == \
        client.get(s["renders"]["reference"].replace("sphere", "surface2")).content
    doc = client.get(f"/v1/results/{rid}")
    assert doc.status_code == 200 and doc.json() == result


def test_result_exr_values(client, result, tmp_path):
    from brdfdiff.imageio import read_exr

    url = result["surfaces"]["surface2"]["maps"]["abs_diff"].replace(".png", ".exr")
    path = tmp_path / "m.exr"
    path.write_bytes(client.get(url).content)
    m = read_exr(path)
    assert m.shape == (H, W) and np.all(np.isfinite(m)) and m.max() > 0


def test_result_errors(client, result):
    rid = result["id"]
    assert "unknown or expired" in _detail(client.get("/v1/results/nope"), 404)
    assert "unknown or expired" in _detail(client.get("/v1/results/nope/flip.png"), 404)
    assert "image" in _detail(client.get(f"/v1/results/{rid}/bogus.png"), 404)
    assert "image" in _detail(client.get(f"/v1/results/{rid}/flip.gif"), 404)
    assert "surface" in _detail(client.get(f"/v1/results/{rid}/flip.png?surface=blob"), 404)
    r = _compare(client)  # no maps requested
    rid2 = r.json()["id"]
    assert r.json()["surfaces"]["surface2"]["maps"] == {}
    assert "not computed" in _detail(client.get(f"/v1/results/{rid2}/flip.png"), 404)
    assert client.get(f"/v1/results/{rid2}/test.exr").status_code == 200


def test_compare_options(client):
    r = _compare(client, metrics=["rmse", "ssim", "rmse"], region="lit", surfaces=["blob"])
    assert r.status_code == 200, r.text
    doc = r.json()
    assert set(doc["surfaces"]["blob"]["metrics"]) == {"rmse", "ssim"}
    assert doc["reproducibility"]["region"] == "lit"
    same = client.post("/v1/compare", json={"reference": GGX_A, "test": GGX_A,
                                            "metrics": ["psnr"], "surfaces": PAPER})
    assert same.json()["surfaces"]["surface2"]["metrics"]["psnr"] == "inf"


def test_compare_other_resolution(client):
    r = _compare(client, resolution=[320, 240], metrics=["rmse"])
    assert r.status_code == 200, r.text
    assert r.json()["surfaces"]["surface2"]["table"]["width"] == 320


@pytest.mark.parametrize("body, status, needle", [
    ({"reference": {"model": "nope"}, "test": GGX_B}, 422, "reference: model: unknown model"),
    ({"reference": GGX_A, "test": {"model": "ggx", "params": {"alpha_x": 2}}}, 422,
     "test: params.alpha_x"),
    ({"reference": GGX_A, "test": {"model": "ggx", "params": {"bogus": 1}}}, 422,
     "test: params.bogus"),
    ({"reference": GGX_A, "test": "ggx"}, 422, "test: expected a material spec object"),
    ({"reference": GGX_A}, 422, "test: field required"),
    ({"reference": GGX_A, "test": GGX_B, "metrics": ["rmse", "bogus"]}, 422,
     "metrics: unknown metric 'bogus'; valid: "),
    ({"reference": GGX_A, "test": GGX_B, "metrics": []}, 422, "metrics"),
    ({"reference": GGX_A, "test": GGX_B, "maps": ["nope"]}, 422, "maps: unknown map 'nope'"),
    ({"reference": GGX_A, "test": GGX_B, "resolution": [100, 100]}, 422, "resolution: 100x100"),
    ({"reference": GGX_A, "test": GGX_B, "resolution": [160]}, 422, "resolution"),
    ({"reference": GGX_A, "test": GGX_B, "resolution": ["160", "120"]}, 422, "resolution.0"),
    ({"reference": GGX_A, "test": GGX_B, "region": "dark"}, 422,
     "region: expected one of image, lit, got 'dark'"),
    ({"reference": GGX_A, "test": GGX_B, "extra": 1}, 422, "extra"),
    ({"reference": GGX_A, "test": GGX_B, "surfaces": "surface2"}, 422, "surfaces"),
    ({"reference": GGX_A, "test": GGX_B, "surfaces": ["surface2", "nope"]}, 404,
     "surfaces: unknown surface 'nope'; available: "),
])
def test_compare_json_errors(client, body, status, needle):
    assert needle in _detail(client.post("/v1/compare", json=body), status)


@pytest.mark.parametrize("raw, needle", [
    (b"{bad json", "body: invalid JSON"),
    (b'{"reference": NaN}', "NaN"),
    (b'{"reference": {"model": "ggx", "params": {"alpha_x": Infinity}}}', "Infinity"),
    (b"[1, 2]", "expected a JSON object"),
    (b"\xff\xfe", "body"),
    (b"", "body: invalid JSON"),
])
def test_compare_bad_json(client, raw, needle):
    r = client.post("/v1/compare", content=raw, headers={"Content-Type": "application/json"})
    assert needle in _detail(r, 422)


def test_compare_unsupported_media(client):
    r = client.post("/v1/compare", content=b"hello", headers={"Content-Type": "text/plain"})
    assert "content type" in _detail(r, 415)
    assert _detail(client.post("/v1/compare", content=b"x"), 415)


# ---------------------------------------------------------------------------- multipart
def _multipart(client, files=None, data=None, url="/v1/compare"):
    return client.post(url, files=files, data=data)


def test_compare_multipart_upload(client, grid_file):
    options = json.dumps({"metrics": ["rmse", "delta_e2000"], "maps": ["flip"],
                          "surfaces": PAPER})
    r = _multipart(client, files={"reference": ("ggx.h5", grid_file, "application/x-hdf5")},
                   data={"test": json.dumps(GGX_B), "options": options})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["reference"]["type"] == "measured" and doc["reference"]["file"] == "ggx.h5"
    assert doc["test"]["model"] == "ggx"
    assert set(doc["surfaces"]["surface2"]["metrics"]) == {
        "rmse", "delta_e2000", "delta_e2000_p95", "delta_e2000_max"}
    assert client.get(doc["surfaces"]["surface2"]["maps"]["flip"]).status_code == 200


def test_compare_multipart_specs_only(client):
    r = _multipart(client, files={"reference": (None, json.dumps(GGX_A)),
                                  "test": (None, json.dumps(GGX_B)),
                                  "options": (None, json.dumps({"surfaces": PAPER}))})
    assert r.status_code == 200, r.text
    assert r.json()["surfaces"]["surface2"]["metrics"] == \
        _compare(client).json()["surfaces"]["surface2"]["metrics"]


def test_compare_multipart_errors(client, grid_file):
    from brdfdiff.brdf.measured.utia import UTIA_NBYTES

    spec = json.dumps(GGX_A)
    cases = [
        ({"reference": ("x.xyz", b"not a brdf at all")}, {"test": spec}, 415,
         "reference: x.xyz: unrecognised BRDF format"),
        ({"reference": ("nan.bin", np.full(UTIA_NBYTES // 8, np.nan).tobytes())},
         {"test": spec}, 422, "reference: nan.bin: UTIA .bin values"),
        ({"reference": ("broken.h5", grid_file[: len(grid_file) // 2])}, {"test": spec}, 422,
         "reference: broken.h5"),
        ({"reference": ("empty.binary", b"")}, {"test": spec}, 422, "empty file"),
        ({"reference": ("bad.binary", b"\x00" * 64)}, {"test": spec}, 422, "bad.binary"),
        (None, {"reference": spec}, 422, "test: form part required"),
        (None, {"reference": spec, "test": "{oops"}, 422, "test: invalid JSON"),
        (None, {"reference": spec, "test": spec, "options": "nope"}, 422, "options: invalid"),
        (None, {"reference": spec, "test": spec, "options": "[]"}, 422, "options: expected"),
        (None, {"reference": spec, "test": spec, "options": '{"metrics": ["x"]}'}, 422,
         "metrics: unknown metric 'x'"),
        (None, {"reference": spec, "test": spec, "what": "1"}, 422, "what: unknown form part"),
        ({"options": ("o.json", b"{}")}, {"reference": spec, "test": spec}, 422,
         "options: expected a JSON text part"),
    ]
    for files, data, status, needle in cases:
        r = _multipart(client, files=files, data=data)
        assert needle in _detail(r, status), (needle, r.text)


def test_multipart_malformed(client):
    r = client.post("/v1/compare", content=b"--x\r\nnonsense",
                    headers={"Content-Type": "multipart/form-data"})
    assert r.status_code == 422
    r = client.post("/v1/compare", content=b"--x\r\nnonsense",
                    headers={"Content-Type": "multipart/form-data; boundary=x"})
    assert _detail(r, 422)


def test_options_in_multipart_may_carry_specs(client):
    options = json.dumps({"reference": GGX_A, "test": GGX_B, "metrics": ["rmse"]})
    r = _multipart(client, files={"options": (None, options)})
    assert r.status_code == 200, r.text


# -------------------------------------------------------------------------------- limits
def test_upload_cap_content_length(http_settings, grid_file):
    with make_client(http_settings, max_upload_bytes=10_000) as c:
        r = c.post("/v1/compare", files={"reference": ("ggx.h5", grid_file)},
                   data={"test": json.dumps(GGX_B)})
        assert "cap" in _detail(r, 413)


def test_upload_cap_while_streaming(http_settings):
    """A chunked body (no Content-Length) is refused once it crosses the cap, unread rest."""
    from brdfdiff.http import create_app

    app = create_app(http_settings.with_(max_upload_bytes=50_000))
    head = b'--b\r\nContent-Disposition: form-data; name="reference"; filename="big.bin"\r\n\r\n'
    chunks = [head] + [b"\0" * 4096] * 1000 + [b"\r\n--b--\r\n"]
    received = []
    sent = []

    async def receive():
        received.append(1)
        i = len(received) - 1
        return {"type": "http.request", "body": chunks[i], "more_body": i + 1 < len(chunks)}

    async def send(message):
        sent.append(message)

    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1",
             "method": "POST", "scheme": "http", "path": "/v1/compare", "raw_path":
             b"/v1/compare", "query_string": b"", "root_path": "",
             "headers": [(b"content-type", b"multipart/form-data; boundary=b"),
                         (b"transfer-encoding", b"chunked")],
             "client": ("127.0.0.1", 1), "server": ("127.0.0.1", 80)}
    asyncio.run(app(scope, receive, send))
    start = next(m for m in sent if m["type"] == "http.response.start")
    body = b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    assert start["status"] == 413
    assert "over 50000 bytes" in json.loads(body)["detail"]
    assert len(received) < 20  # stopped reading just past the cap (13 chunks of 4 KiB)


def test_json_cap(http_settings):
    with make_client(http_settings, max_json_bytes=100) as c:
        r = c.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B, "surfaces": ["x"] * 5})
        assert _detail(r, 413)


def test_deeply_nested_json_is_a_422_naming_the_limit(client):
    """5,000 nested lobe sums (60 kB) used to be a RecursionError and a 500."""
    from brdfdiff.http.errors import MAX_JSON_DEPTH

    deep = '{"lobes": [' * 5000 + '{"model": "lambert"}' + "]}" * 5000
    body = '{"reference": ' + deep + ', "test": {"model": "lambert"}}'
    r = client.post("/v1/compare", content=body, headers={"Content-Type": "application/json"})
    detail = _detail(r, 422)
    assert f"deeper than {MAX_JSON_DEPTH} levels" in detail
    # brackets inside strings do not count
    ok = {"reference": {"model": "lambert", "name": "[[[[{{{{" * 10}, "test": GGX_B}
    assert _compare(client, **{k: v for k, v in ok.items() if k != "test"}).status_code == 200


@pytest.mark.parametrize("spec, needle", [
    ({"lobes": [{"lobes": [{"lobes": [{"lobes": [{"lobes": [{"model": "lambert"}]}]}]}]}]},
     "lobe sums nested deeper than 4 levels"),
    ({"lobes": [{"model": "lambert", "params": {"albedo": 0.01}}] * 17},
     "more than 16 lobes"),
])
def test_lobe_limits(client, spec, needle):
    r = client.post("/v1/compare", json={"reference": spec, "test": GGX_B})
    assert needle in _detail(r, 422)


def test_blind_spot_in_the_result_and_its_picture(client):
    r = _compare(client, surfaces=["surface2", "surface2-stack2"])
    assert r.status_code == 200, r.text
    doc = r.json()
    one, stack = doc["surfaces"]["surface2"], doc["surfaces"]["surface2-stack2"]
    b = one["blind_spot"]
    assert set(b) >= {"visible_fraction", "domain_error", "seen_error", "unseen_regions",
                      "measure", "samples_per_cell"}
    assert 0 < b["visible_fraction"] < 1 and b["measure"] == "log_luminance"
    assert stack["blind_spot"]["visible_fraction"] >= b["visible_fraction"]  # union of views
    assert b["domain_error"] == stack["blind_spot"]["domain_error"]  # independent of tables
    png = client.get(one["blind_spot_image"])
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert Image.open(io.BytesIO(png.content)).size[0] > 600
    exr = client.get(one["blind_spot_image"].replace(".png", ".exr"))
    assert "png only" in _detail(exr, 404)
    same = _compare(client, test=GGX_A).json()["surfaces"]["surface2"]["blind_spot"]
    assert same["visible_fraction"] is None and "do not differ" in same["reason"]
    off = _compare(client, blind_spot=False).json()["surfaces"]["surface2"]
    assert "blind_spot" not in off and "blind_spot_image" not in off
    bad = _compare(client, blind_spot_samples=9)
    assert "blind_spot_samples" in _detail(bad, 422)


def test_blind_spot_domain_option(client):
    """GGX_A and GGX_B are isotropic: auto counts the isotropic cells; 4d is kept on request;
    the picture follows the report's domain, and a bad value is a 422 naming the field."""
    auto = _compare(client).json()
    b = auto["surfaces"]["surface2"]["blind_spot"]
    assert b["domain"] == "isotropic"
    assert auto["reproducibility"]["blind_spot"]["isotropy"]["pair_isotropic"] is True
    four = _compare(client, blind_spot_domain="4d").json()["surfaces"]["surface2"]
    assert four["blind_spot"]["domain"] == "4d"
    assert four["blind_spot"]["visible_fraction"] != b["visible_fraction"]
    iso_png = client.get(auto["surfaces"]["surface2"]["blind_spot_image"])
    four_png = client.get(four["blind_spot_image"])
    assert iso_png.status_code == four_png.status_code == 200
    w_iso, h_iso = Image.open(io.BytesIO(iso_png.content)).size
    w_4d, h_4d = Image.open(io.BytesIO(four_png.content)).size
    assert h_iso < h_4d  # two strips of 13 blocks against two square onion panels
    assert "blind_spot_domain" in _detail(_compare(client, blind_spot_domain="3d"), 422)


def test_released_images_do_not_rerun_the_metrics(http_settings, monkeypatch):
    """Downloading an image of a result whose images were let go re-creates the renders and
    maps only: the metrics (counted at the engine's one call site) do not run again, and the
    image is the one a fresh compare gives."""
    import brdfdiff.engine as engine

    calls = []
    real = engine.compute_metrics_trusted

    def counted(ctx, metrics, *args, **kwargs):
        calls.append(list(metrics))
        return real(ctx, metrics, *args, **kwargs)

    monkeypatch.setattr(engine, "compute_metrics_trusted", counted)
    with make_client(http_settings, result_images=1) as c:
        first = _compare(c, maps=["ssim", "flip"]).json()
        assert calls and all(calls)  # the compare ran its metrics
        url = first["surfaces"]["surface2"]["maps"]["flip"]
        _compare(c, test={"model": "ggx", "params": {"alpha_x": 0.4, "alpha_y": 0.4}})
        assert c.app.state.service.results.get(first["id"]).surfaces is None
        del calls[:]
        got = c.get(url)
        assert got.status_code == 200
        assert all(m == [] for m in calls), calls  # no metric computed for the image
        fresh = _compare(c, maps=["ssim", "flip"]).json()["surfaces"]["surface2"]
        assert c.get(fresh["maps"]["flip"]).content == got.content


def test_released_images_are_recomputed_identically(http_settings):
    # a window of one result with images: the first result's images are released when the
    # second is made, and are then recomputed from its recipe, byte for byte the same
    with make_client(http_settings, result_images=1) as c:
        first = _compare(c, maps=["delta_e2000", "abs_diff"]).json()
        s = first["surfaces"]["surface2"]
        urls = [s["maps"]["delta_e2000"], s["renders"]["test"],
                s["maps"]["abs_diff"].replace(".png", ".exr")]
        before = [c.get(u).content for u in urls[:1]]  # one encoded while still held
        service = c.app.state.service
        _compare(c, test={"model": "ggx", "params": {"alpha_x": 0.4, "alpha_y": 0.4}})
        held = service.results.get(first["id"])
        assert held is not None and held.surfaces is None  # document kept, images let go
        assert c.get(f"/v1/results/{first['id']}").json() == first
        after = [c.get(u) for u in urls]
        assert all(r.status_code == 200 for r in after)
        # recomputed, held again, with the lifetime it had (not a new one)
        again_held = service.results.get(first["id"])
        assert again_held.surfaces is not None and again_held.created == held.created
        assert after[0].content == before[0]
    # the same images from a service that never released them
    with make_client(http_settings) as c:
        again = _compare(c, maps=["delta_e2000", "abs_diff"]).json()
        s2 = again["surfaces"]["surface2"]
        fresh = [c.get(u).content for u in (s2["maps"]["delta_e2000"], s2["renders"]["test"],
                                           s2["maps"]["abs_diff"].replace(".png", ".exr"))]
    assert [r.content for r in after[:2]] == fresh[:2]
    from brdfdiff.imageio import read_exr

    def exr(data, path):
        path.write_bytes(data)
        return read_exr(path)

    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        np.testing.assert_array_equal(exr(after[2].content, Path(tmp) / "a.exr"),
                                      exr(fresh[2], Path(tmp) / "b.exr"))


def test_http_maps_are_the_cli_maps_byte_for_byte(client, result, http_tables, tmp_path,
                                                   monkeypatch):
    """Every map name and both renders: the PNG a client downloads is the file
    ``brdfdiff compare --maps`` writes for the same pair, surface and size (one styling, the
    metric's, and one PNG encoder)."""
    from brdfdiff.cli import main
    from brdfdiff.maps import MAP_NAMES

    monkeypatch.setenv("BRDFDIFF_TABLES", str(http_tables))
    maps = tmp_path / "maps"
    rc = main(["compare", json.dumps(GGX_A), json.dumps(GGX_B), "--surface", "surface2",
               "--resolution", f"{W}x{H}", "--maps", str(maps)])
    assert rc == 0
    urls = result["surfaces"]["surface2"]["maps"]
    assert set(urls) == set(MAP_NAMES)
    for name in MAP_NAMES:
        got = client.get(urls[name])
        assert got.status_code == 200
        assert got.content == (maps / f"surface2_{name}.png").read_bytes(), name
    for render, stem in (("reference", "ref"), ("test", "test")):
        got = client.get(result["surfaces"]["surface2"]["renders"][render])
        assert got.content == (maps / f"surface2_{stem}.png").read_bytes(), render


def test_a_slow_disk_never_stalls_the_event_loop(http_settings, tmp_path, monkeypatch):
    """A second process's view of a result (nothing in memory: the document and the images
    come from the shared data directory) on a disk that takes 0.2 s per call, simulated: a
    ticker on the service's event loop sees no gap over 10 ms while the reads run."""
    import threading
    import time as _time

    from brdfdiff.http.storage import ResultDisk

    with make_client(http_settings, data_dir=tmp_path) as a:
        doc = _compare(a, maps=["abs_diff"]).json()
        url = doc["surfaces"]["surface2"]["maps"]["abs_diff"]
        assert a.get(url).status_code == 200  # encoded once: kept on disk
    for name in ("get", "get_image", "put_image"):
        real = getattr(ResultDisk, name)

        def slow(self, *args, _real=real):
            _time.sleep(0.2)
            return _real(self, *args)

        monkeypatch.setattr(ResultDisk, name, slow)
    with make_client(http_settings, data_dir=tmp_path) as b:
        gaps, stop = [], threading.Event()

        async def ticker():
            loop = asyncio.get_running_loop()
            last = loop.time()
            while not stop.is_set():
                await asyncio.sleep(0.001)
                now = loop.time()
                gaps.append(now - last)
                last = now

        import gc

        b.get(f"/v1/results/{doc['id']}")  # the first request's one-time set-up (imports)
        gc.collect()
        gc.disable()  # a collection pause is not what this measures
        try:
            b.portal.start_task_soon(ticker)
            _time.sleep(0.05)
            assert b.get(f"/v1/results/{doc['id']}").json()["id"] == doc["id"]
            got = b.get(url)
            stop.set()
            _time.sleep(0.01)
        finally:
            gc.enable()
    assert got.status_code == 200
    # the reads took 0.4 s; on the loop they stalled it 0.2 s per read (measured before)
    assert len(gaps) > 100 and max(gaps) <= 0.010, max(gaps)


def test_images_download_when_no_result_keeps_its_images(http_settings):
    # result_images=0: every image is recomputed from the recipe, and the store lets the
    # recomputed arrays go at once; the download must use what was computed (it was a 500)
    with make_client(http_settings) as c:
        held = _compare(c, maps=["delta_e2000"]).json()["surfaces"]["surface2"]
        want = [c.get(held["renders"]["reference"]).content,
                c.get(held["maps"]["delta_e2000"]).content]
    with make_client(http_settings, result_images=0) as c:
        s = _compare(c, maps=["delta_e2000"]).json()["surfaces"]["surface2"]
        got = [c.get(s["renders"]["reference"]), c.get(s["maps"]["delta_e2000"])]
        assert [r.status_code for r in got] == [200, 200]
        assert [r.content for r in got] == want


@pytest.mark.parametrize("route", ["/v1/compare", "/v1/compare/batch"])
def test_a_body_that_is_not_utf8_is_a_422_on_both_compare_routes(client, route):
    """A JSON body that cannot even be decoded gets the 422 of every bad body (FastAPI's own
    answer for the batch route's typed body is an undocumented 400)."""
    r = client.post(route, content=b"\xff\xfe\x18\xff\n\xff\xffG\xff",
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and r.json() == {"detail": "body: not UTF-8 text"}
