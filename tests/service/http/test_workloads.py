"""Real workloads over real loopback servers: two MERL files, upload once / compare many,
batches, gzip uploads and bombs, and ``brdfdiff serve --processes 2`` sharing results."""

from __future__ import annotations

import gzip
import hashlib
import json
import time
import zlib

import httpx
import pytest
from _http_support import GGX_A, GGX_B, ServeProcess, make_client

MERL_BYTES = 34_992_012
METRICS = ["rmse", "delta_e2000"]
#: Tests about uploads, batches and processes name the paper's surface (not the default).
PAPER = ["surface2"]


def _serve(tmp, http_tables, *extra) -> ServeProcess:
    """``brdfdiff serve`` with the default limits and worker count (160x120 tables for
    speed), to start with ``with``."""
    return ServeProcess(tmp, http_tables, *extra, env={"BRDFDIFF_WORKERS": None})


def _wait_warm(server: ServeProcess) -> None:
    """Wait until ``server`` is ready and every one of its processes answers."""
    server.wait_for(server.ready)
    base = server.base
    ok, deadline = 0, time.monotonic() + 240
    while ok < 10 and time.monotonic() < deadline:  # every process warm (new connections)
        ok = ok + 1 if httpx.get(f"{base}/v1/health", timeout=5).status_code == 200 else 0
        time.sleep(0.05)


@pytest.fixture(scope="module")
def live(http_tables, tmp_path_factory):
    """One ``brdfdiff serve`` with the default limits (160x120 tables for speed)."""
    with _serve(tmp_path_factory.mktemp("live"), http_tables) as server:
        _wait_warm(server)
        yield server.base, server.proc


@pytest.fixture(scope="module")
def merl_files(tmp_path_factory):
    """Two real-size MERL files (34,992,012 bytes each) written by brdfdiff.brdf.write_merl."""
    from brdfdiff.brdf import parse_material, write_merl

    d = tmp_path_factory.mktemp("merl")
    out = {}
    for name, spec in (("ref.binary", GGX_A), ("test.binary", GGX_B)):
        write_merl(d / name, parse_material(spec))
        out[name] = (d / name).read_bytes()
        assert len(out[name]) == MERL_BYTES
    return out


def _vm_hwm_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    return 0


# ------------------------------------------------------------------- two MERL files, by id
@pytest.mark.slow
def test_two_merl_files_compare_over_http_with_default_settings(live, merl_files):
    base, _ = live
    files = {"reference": ("ref.binary", merl_files["ref.binary"]),
             "test": ("test.binary", merl_files["test.binary"])}
    r = httpx.post(f"{base}/v1/compare", files=files,
                   data={"options": json.dumps({"metrics": METRICS})}, timeout=120)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["reference"]["format"] == "merl" and doc["reference"]["size_bytes"] == MERL_BYTES
    # no surface named: MERL files are isotropic, so the surface that sees most of the
    # isotropic domain (brdfdiff.surface_choice), and the result says which and why
    choice = doc["reproducibility"]["surface_choice"]
    assert choice["chosen"] == "default" and choice["surfaces"] == ["waves-iso"], choice
    assert choice["domain"] == "isotropic" and "isotropic" in choice["reason"], choice
    assert set(doc["surfaces"]) == {"waves-iso"}
    assert doc["surfaces"]["waves-iso"]["metrics"]["rmse"] > 0
    blind = doc["surfaces"]["waves-iso"]["blind_spot"]  # on by default
    assert blind is not None and blind["domain"] == "isotropic"


@pytest.mark.slow
def test_upload_once_then_compare_by_id_matches_multipart(live, merl_files):
    base, _ = live
    with httpx.Client(base_url=base, timeout=120) as c:
        ids = {}
        for name, data in merl_files.items():
            r = c.post("/v1/brdfs", params={"filename": name}, content=data,
                       headers={"Content-Type": "application/octet-stream"})
            assert r.status_code in (200, 201), r.text
            info = r.json()
            assert info["id"] == "sha256:" + hashlib.sha256(data).hexdigest()
            assert info["format"] == "merl" and info["size_bytes"] == MERL_BYTES
            assert info["filename"] == name
            ids[name] = info["id"]
            assert c.head(f"/v1/brdfs/{info['id']}").status_code == 200
            assert c.get(f"/v1/brdfs/{info['id']}").json()["size_bytes"] == MERL_BYTES
        again = c.post("/v1/brdfs", params={"filename": "ref.binary"},
                       content=merl_files["ref.binary"])
        assert again.status_code == 200 and again.json()["created"] is False
        multipart = c.post("/v1/compare", files={
            "reference": ("ref.binary", merl_files["ref.binary"]),
            "test": ("test.binary", merl_files["test.binary"])},
            data={"options": json.dumps({"metrics": METRICS, "surfaces": PAPER})}).json()
        body = {"reference": {"id": ids["ref.binary"]}, "test": {"id": ids["test.binary"]},
                "metrics": METRICS, "surfaces": PAPER}
        for _ in range(3):
            r = c.post("/v1/compare", json=body)
            assert r.status_code == 200, r.text
            doc = r.json()
            for key in ("reference", "test"):
                assert doc[key] == multipart[key]
            assert doc["surfaces"]["surface2"]["metrics"] == \
                multipart["surfaces"]["surface2"]["metrics"]
            assert doc["surfaces"]["surface2"]["blind_spot"] == \
                multipart["surfaces"]["surface2"]["blind_spot"]
        render = c.post("/v1/render", json={"brdf": {"id": ids["ref.binary"]}})
        assert render.status_code == 200 and render.content[:4] == b"\x89PNG"


@pytest.mark.slow
def test_gzip_upload_has_the_id_of_the_plain_file(live, merl_files):
    base, _ = live
    data = merl_files["ref.binary"]
    packed = gzip.compress(data, compresslevel=1)
    r = httpx.post(f"{base}/v1/brdfs", files={"file": ("ref.binary.gz", packed)}, timeout=120)
    assert r.status_code in (200, 201), r.text
    assert r.json()["id"] == "sha256:" + hashlib.sha256(data).hexdigest()
    r = httpx.post(f"{base}/v1/brdfs", params={"filename": "ref.binary"}, content=packed,
                   headers={"Content-Encoding": "gzip"}, timeout=120)
    assert r.status_code == 200 and r.json()["filename"] == "ref.binary", r.text


def _zero_bomb(gib: int) -> bytes:
    """gzip of ``gib`` GiB of zeros, built from full-flushed 1 MiB deflate blocks (each one
    compresses to the same ~1 KB, so only three are compressed).  The trailer's CRC is that of
    the three compressed blocks: a server that reads that far has already failed."""
    c = zlib.compressobj(9, zlib.DEFLATED, 31)
    z = bytes(1 << 20)
    first = c.compress(z) + c.flush(zlib.Z_FULL_FLUSH)
    block = c.compress(z) + c.flush(zlib.Z_FULL_FLUSH)
    last = c.compress(z) + c.flush()
    return first + block * (gib * 1024 - 2) + last


@pytest.mark.slow
def test_gzip_bomb_is_a_quick_413_with_bounded_memory(live):
    base, proc = live
    bomb = _zero_bomb(10)  # ~10 MB on the wire, 10 GiB inflated (deflate tops out ~1030:1)
    small = _zero_bomb(1)  # ~1 MB, 1 GiB inflated
    assert len(small) < 1.1e6 and len(bomb) < 11e6
    before = _vm_hwm_kib(proc.pid)
    t0 = time.perf_counter()
    with httpx.Client(base_url=base, timeout=60) as c:
        r1 = c.post("/v1/brdfs", files={"file": ("bomb.binary.gz", bomb)})
        r2 = c.post("/v1/brdfs", params={"filename": "bomb.binary"}, content=small,
                    headers={"Content-Encoding": "gzip"})
        r3 = c.post("/v1/compare", files={"reference": ("bomb.binary.gz", small),
                                          "test": (None, json.dumps(GGX_B))})
    elapsed = time.perf_counter() - t0
    for r in (r1, r2, r3):
        assert r.status_code == 413, r.text
        assert "bomb.binary" in r.json()["detail"] and "cap" in r.json()["detail"]
    assert elapsed < 15, elapsed
    grown_mib = (_vm_hwm_kib(proc.pid) - before) / 1024
    assert grown_mib < 300, f"peak RSS grew by {grown_mib:.0f} MiB"


# --------------------------------------------------------------------- eviction and batches
def test_evicted_id_is_a_404_that_says_upload_it_again(http_settings, grid_file, tmp_path):
    from brdfdiff.brdf import parse_material, write_grid
    from brdfdiff.brdf.measured.grid import default_phi_axis, default_theta_axis

    t, p = default_theta_axis(6), default_phi_axis(12)
    write_grid(tmp_path / "a.h5", parse_material(GGX_A), t, p, t, p)
    other = (tmp_path / "a.h5").read_bytes()
    budget = max(len(grid_file), len(other)) + 10  # room for one file only
    with make_client(http_settings, brdf_disk_bytes=budget, data_dir=tmp_path / "data") as c:
        first = c.post("/v1/brdfs", files={"file": ("ggx.h5", grid_file)})
        assert first.status_code == 201, first.text
        fid = first.json()["id"]
        assert c.post("/v1/compare", json={"reference": {"id": fid}, "test": GGX_A,
                                           "metrics": ["rmse"]}).status_code == 200
        assert c.post("/v1/brdfs", files={"file": ("a.h5", other)}).status_code == 201
        r = c.post("/v1/compare", json={"reference": {"id": fid}, "test": GGX_A})
        assert r.status_code == 404
        assert "upload it again" in r.json()["detail"] and "reference" in r.json()["detail"]
        assert c.head(f"/v1/brdfs/{fid}").status_code == 404
        assert "upload it again" in c.get(f"/v1/brdfs/{fid}").json()["detail"]
        assert not list((tmp_path / "data" / "brdfs").glob(".*tmp"))  # nothing half-written
        bad = c.post("/v1/compare", json={"reference": {"id": "sha256:abc"}, "test": GGX_A})
        assert bad.status_code == 422 and "reference.id" in bad.json()["detail"]


def test_batch_of_20_equals_20_single_compares_in_order(http_settings):
    tests = [{"model": "ggx", "params": {"alpha_x": 0.1 + 0.02 * k, "alpha_y": 0.3}}
             for k in range(20)]
    with make_client(http_settings, reference_cache_bytes=0) as c:
        r = c.post("/v1/compare/batch", json={"reference": GGX_A, "tests": tests,
                                              "maps": ["flip"], "surfaces": PAPER})
        assert r.status_code == 200, r.text
        batch = r.json()
        assert batch["count"] == 20 and len(batch["results"]) == 20
        for k, test in enumerate(tests):
            single = c.post("/v1/compare", json={"reference": GGX_A, "test": test,
                                                 "maps": ["flip"], "surfaces": PAPER}).json()
            got = batch["results"][k]
            assert got["test"] == single["test"]
            assert got["surfaces"]["surface2"]["metrics"] == \
                single["surfaces"]["surface2"]["metrics"]
            assert got["surfaces"]["surface2"]["blind_spot"] == \
                single["surfaces"]["surface2"]["blind_spot"]
        png = c.get(batch["results"][7]["surfaces"]["surface2"]["maps"]["flip"])
        assert png.status_code == 200 and png.content[:4] == b"\x89PNG"
    with make_client(http_settings, max_batch=3) as c:
        r = c.post("/v1/compare/batch", json={"reference": GGX_A, "tests": tests[:4]})
        assert r.status_code == 422 and "tests" in r.json()["detail"]


# ------------------------------------------------------------------------ several processes
@pytest.mark.slow
def test_two_processes_share_results_and_map_urls(http_tables, tmp_path):
    with _serve(tmp_path, http_tables, "--processes", "2") as server:
        _wait_warm(server)
        proc, base = server.proc, server.base
        r = httpx.post(f"{base}/v1/compare", json={"reference": GGX_A, "test": GGX_B,
                                                   "maps": ["flip", "delta_e2000"],
                                                   "surfaces": PAPER}, timeout=60)
        assert r.status_code == 200, r.text
        doc = r.json()
        urls = [*doc["surfaces"]["surface2"]["maps"].values(),
                *doc["surfaces"]["surface2"]["renders"].values()]
        seen, bodies = set(), {}
        for k in range(120):
            url = urls[k % len(urls)]
            resp = httpx.get(f"{base}{url}", timeout=60)  # a new connection every time
            assert resp.status_code == 200, resp.text
            assert resp.content[:4] == b"\x89PNG"
            assert bodies.setdefault(url, resp.content) == resp.content
            seen.add(resp.headers["x-brdfdiff-process"])
            jd = httpx.get(f"{base}/v1/results/{doc['id']}", timeout=60)
            assert jd.status_code == 200 and jd.json()["id"] == doc["id"]
            if len(seen) == 2 and k >= 3 * len(urls):
                break
        assert len(seen) == 2, f"only process(es) {seen} answered"
    assert proc.returncode == 0
