"""The render router: POST /v1/render."""

from __future__ import annotations

import io
import json

import pytest
from _http_support import GGX_A, SMALL
from _http_support import error_detail as _detail
from PIL import Image

W, H = SMALL




# -------------------------------------------------------------------------------- render
def test_render_png_and_exr(client, tmp_path):
    from brdfdiff.imageio import read_exr

    r = client.post("/v1/render", json={"brdf": GGX_A, "surface": "blob"})
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert Image.open(io.BytesIO(r.content)).size == (W, H)
    r = client.post("/v1/render", json={"brdf": GGX_A, "format": "exr"})
    assert r.status_code == 200 and r.headers["content-type"] == "image/x-exr"
    (tmp_path / "r.exr").write_bytes(r.content)
    img = read_exr(tmp_path / "r.exr")
    assert img.shape == (H, W, 3) and img.max() > 0


def test_render_multipart(client, grid_file):
    r = client.post("/v1/render", files={"brdf": ("ggx.h5", grid_file)},
                    data={"options": json.dumps({"surface": "surface3", "format": "png"})})
    assert r.status_code == 200, r.text
    assert Image.open(io.BytesIO(r.content)).size == (W, H)


@pytest.mark.parametrize("body, status, needle", [
    ({"brdf": GGX_A, "format": "tiff"}, 422, "format"),
    ({"brdf": GGX_A, "surface": "nope"}, 404, "surface: unknown surface"),
    ({"brdf": GGX_A, "resolution": [1, 1]}, 422, "resolution: 1x1"),
    ({"brdf": {"model": "ggx", "params": {"f0": [0.1, 0.2]}}}, 422, "brdf: params.f0"),
    ({"surface": "blob"}, 422, "brdf: field required"),
])
def test_render_errors(client, body, status, needle):
    assert needle in _detail(client.post("/v1/render", json=body), status)


def test_render_unrecognised_upload(client):
    r = client.post("/v1/render", files={"brdf": ("a.txt", b"hello")})
    assert "unrecognised BRDF format" in _detail(r, 415)
