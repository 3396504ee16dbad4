"""The viewer's array packs over HTTP (``brdfdiff.http.routers.pixels``), read as a client
reads them, with a real uvicorn on loopback; no browser needed (the page's use of them is
``test_viewer.py``)."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from _http_support import SMALL, serve_in_thread

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def store(http_tables):
    from brdfdiff.table_store import TableStore

    return TableStore(http_tables)


@pytest.fixture(scope="module")
def server_url(http_settings, store):
    from brdfdiff.http import create_app

    with serve_in_thread(create_app(http_settings, store=store)) as base:
        yield base


def test_pixel_packs_over_http(server_url, store):
    """The array packs as a client reads them, and their errors (4xx JSON detail)."""
    from brdfdiff.http.routers.pixels import unpack_arrays

    r = httpx.get(f"{server_url}/v1/tables/surface2/pixels", timeout=30)
    assert r.status_code == 200 and r.headers["content-type"] == "application/octet-stream"
    header, arrays = unpack_arrays(r.content)
    table = store.get("surface2", SMALL)
    assert header["content_digest"] == table.digest and header["views"] == 1
    for k in ("theta_i", "phi_i", "theta_v", "phi_v", "mask", "light_distance"):
        np.testing.assert_array_equal(arrays[k], table.data[k])
    again = httpx.get(f"{server_url}/v1/tables/surface2/pixels",
                      headers={"If-None-Match": r.headers["etag"]}, timeout=30)
    assert again.status_code == 304
    for path, status, words in [
        ("/v1/tables/nope/pixels", 404, "unknown surface"),
        ("/v1/tables/surface2/pixels?view=1", 422, "view: 1 is out of range"),
        ("/v1/tables/surface2/pixels?view=-1", 422, "view"),
        ("/v1/tables/surface2/pixels?resolution=7x7", 422, "resolution"),
        ("/v1/results/NoSuchResult1/pixels", 404, "unknown or expired"),
        ("/v1/results/NoSuchResult1/cells", 404, "unknown or expired"),
    ]:
        e = httpx.get(server_url + path, timeout=30)
        assert e.status_code == status, (path, e.text)
        assert words in e.json()["detail"], (path, e.text)
    body = {"reference": {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}},
            "test": {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}},
            "surfaces": ["surface2"], "maps": [], "blind_spot": False}
    doc = httpx.post(f"{server_url}/v1/compare", json=body, timeout=60).json()
    r = httpx.get(f"{server_url}/v1/results/{doc['id']}/pixels", timeout=30)
    header, arrays = unpack_arrays(r.content)
    assert header["maps"] == ["delta_e2000"] and "computed" in header["delta_e2000_source"]
    assert header["light_intensity"] == 1.0  # f_r = L / (cos theta_i * I / d^2)
    assert arrays["reference_linear"].shape == (SMALL[1], SMALL[0], 3)
    assert np.all(arrays["delta_e2000"] >= 0) and arrays["delta_e2000"].max() > 0
    e = httpx.get(f"{server_url}/v1/results/{doc['id']}/cells", timeout=30)
    assert e.status_code == 404 and "no blind-spot report" in e.json()["detail"]
    e = httpx.get(f"{server_url}/v1/results/{doc['id']}/pixels?surface=sphere", timeout=30)
    assert e.status_code == 404 and "not in result" in e.json()["detail"]
    schema = httpx.get(f"{server_url}/openapi.json", timeout=30).json()
    for path in ("/v1/tables/{name}/pixels", "/v1/results/{result_id}/pixels",
                 "/v1/results/{result_id}/cells"):
        content = schema["paths"][path]["get"]["responses"]["200"]["content"]
        assert list(content) == ["application/octet-stream"], (path, content)


def test_pixel_packs_of_a_result_whose_images_were_released(http_settings, server_url):
    """A result past the image window (BRDFDIFF_RESULT_IMAGES=0) has its arrays recomputed
    from its recipe: the same pack as from a server that kept them."""
    from _http_support import make_client

    from brdfdiff.http.routers.pixels import unpack_arrays

    body = {"reference": {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}},
            "test": {"model": "beckmann", "params": {"alpha_x": 0.3, "alpha_y": 0.3}},
            "surfaces": ["surface2-stack2"], "maps": ["delta_e2000", "flip"]}
    kept = httpx.post(f"{server_url}/v1/compare", json=body, timeout=60).json()
    want = unpack_arrays(httpx.get(f"{server_url}/v1/results/{kept['id']}/pixels",
                                   params={"surface": "surface2-stack2", "view": 1},
                                   timeout=30).content)
    want_cells = unpack_arrays(httpx.get(f"{server_url}/v1/results/{kept['id']}/cells",
                                         timeout=30).content)
    with make_client(http_settings, result_images=0) as client:
        doc = client.post("/v1/compare", json=body).json()
        rid = doc["id"]
        assert client.app.state.service.results.get(rid).surfaces is None
        got = unpack_arrays(client.get(f"/v1/results/{rid}/pixels",
                                       params={"surface": "surface2-stack2", "view": 1}).content)
        cells = unpack_arrays(client.get(f"/v1/results/{rid}/cells").content)
    assert got[0]["maps"] == ["delta_e2000", "flip"] and got[0]["views"] == 2
    assert got[0]["map_ranges"]["flip"] == [0.0, 1.0]
    for k in ("reference_linear", "test_linear", "delta_e2000", "flip"):
        np.testing.assert_array_equal(got[1][k], want[1][k])
    for k in ("difference", "seen"):
        np.testing.assert_array_equal(cells[1][k], want_cells[1][k])
