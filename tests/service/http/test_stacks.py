"""View stacks through the HTTP API: listed, downloadable, comparable."""

import io

import h5py
from _http_support import SMALL

GGX_A = {"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.3, "f0": 0.04}}
GGX_B = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.3, "f0": 0.04}}


def test_stack_is_listed_with_union_coverage(client):
    items = {s["name"]: s for s in client.get("/v1/surfaces").json()}
    stack = items["surface2-stack2"]
    assert stack["resolution"] == list(SMALL)
    assert 0 < stack["coverage_4d"] < 1


def test_stack_download_is_a_stacked_table(client):
    r = client.get("/v1/tables/surface2-stack2")
    assert r.status_code == 200 and r.headers["content-type"] == "application/x-hdf5"
    with h5py.File(io.BytesIO(r.content)) as f:
        assert f.attrs["stack_size"] == 2 and "view0" in f and "view1" in f
    csv = client.get("/v1/tables/surface2-stack2?format=csv").text.splitlines()
    assert csv[1] == "x,y,mask,theta_i,phi_i,theta_v,phi_v"
    # Rows of view 1 follow view 0 (y offset by the view height).
    assert max(int(line.split(",")[1]) for line in csv[2:]) >= SMALL[1]


def test_compare_on_a_stack_reports_views(client):
    r = client.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B,
                                         "surfaces": ["surface2-stack2"], "maps": ["flip"]})
    assert r.status_code == 200, r.text
    body = r.json()
    surface = body["surfaces"]["surface2-stack2"]
    assert surface["metrics"]["delta_e2000"] > 0
    png = client.get(surface["maps"]["flip"])
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"


def test_waves_and_its_stacks_are_served(client):
    items = {s["name"]: s for s in client.get("/v1/surfaces").json()}
    for name in ("waves", "waves-stack4", "waves-stack8"):
        assert name in items and 0 < items[name]["coverage_4d"] < 1
    r = client.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B,
                                         "surfaces": ["waves-stack8"]})
    assert r.status_code == 200, r.text
    assert len(r.json()["surfaces"]["waves-stack8"]["views"]) == 8
