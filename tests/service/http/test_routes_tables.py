"""The tables router: /v1/surfaces and /v1/tables/{name}."""

from __future__ import annotations

import io

import h5py
import numpy as np
import pytest
from _http_support import SMALL, make_client
from _http_support import error_detail as _detail

W, H = SMALL
SHIPPED = {"sphere", "blob", "surface1", "surface2", "surface3"}


def test_surfaces(client):
    r = client.get("/v1/surfaces")
    assert r.status_code == 200
    items = {s["name"]: s for s in r.json()}
    assert SHIPPED <= set(items) == set(client.get("/v1/health").json()["tables"]["available"])
    s2 = items["surface2"]
    assert s2["resolution"] == [W, H]
    assert 0 < s2["coverage_4d"] < 1 and 0 <= s2["dark_fraction"] < 1
    assert s2["parameters"]["nr"] == 14.5
    assert s2["table_url"] == "/v1/tables/surface2"


# ------------------------------------------------------------------------------- tables
def test_table_download(client, http_tables):
    from brdfdiff.table_store import TableStore

    table = TableStore(http_tables).get("surface2", SMALL)
    r = client.get("/v1/tables/surface2")
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/x-hdf5"
    assert r.headers["etag"] == f'"{table.digest}"'
    assert int(r.headers["content-length"]) == len(r.content) == table.path.stat().st_size
    with h5py.File(io.BytesIO(r.content), "r") as f:
        assert f["mask"].shape == (H, W)


def test_table_conditional_and_head(client):
    etag = client.get("/v1/tables/blob").headers["etag"]
    for inm in (etag, f"W/{etag}", f'"other", {etag}', "*"):
        r = client.get("/v1/tables/blob", headers={"If-None-Match": inm})
        assert r.status_code == 304 and r.headers["etag"] == etag and r.content == b""
    assert client.get("/v1/tables/blob", headers={"If-None-Match": '"x"'}).status_code == 200
    h = client.head("/v1/tables/blob")
    assert h.status_code == 200 and h.content == b""
    assert int(h.headers["content-length"]) > 0 and h.headers["etag"] == etag


def test_table_csv(client, http_tables):
    from brdfdiff.table_store import TableStore

    table = TableStore(http_tables).get("surface1", SMALL)
    r = client.get("/v1/tables/surface1", params={"format": "csv"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    lines = r.text.splitlines()
    assert lines[0].startswith("#") and lines[1] == "x,y,mask,theta_i,phi_i,theta_v,phi_v"
    assert len(lines) - 2 == int(np.count_nonzero(table["mask"]))
    x, y, mask, ti, *_ = (float(v) for v in lines[2].split(","))
    assert mask == table["mask"][int(y), int(x)]
    assert ti == pytest.approx(np.degrees(table["theta_i"][int(y), int(x)]), abs=1e-5)
    h = client.head("/v1/tables/surface1?format=csv")
    assert h.status_code == 200 and int(h.headers["content-length"]) == len(r.content)
    etag = r.headers["etag"]
    assert client.get("/v1/tables/surface1?format=csv",
                      headers={"If-None-Match": etag}).status_code == 304


def test_table_errors(client):
    assert "unknown surface" in _detail(client.get("/v1/tables/nope"), 404)
    assert client.get("/v1/tables/..%2F..%2Fetc%2Fpasswd").status_code == 404
    assert client.get("/v1/tables/%2Fetc%2Fpasswd").status_code == 404
    assert "format" in _detail(client.get("/v1/tables/surface2?format=xml"), 422)
    assert "resolution" in _detail(client.get("/v1/tables/surface2?resolution=7x7"), 422)
    assert "resolution" in _detail(client.get("/v1/tables/surface2?resolution=big"), 422)


def test_table_not_built(http_settings):
    with make_client(http_settings, build_missing=False) as c:
        assert "not built" in _detail(c.get("/v1/tables/surface2?resolution=1280x960"), 404)
