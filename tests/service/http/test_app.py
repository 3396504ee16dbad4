"""The assembled app: work pool and result store bounds, token, CORS, settings, the reference
cache."""

from __future__ import annotations

import asyncio
import threading

import numpy as np
import pytest
from _http_support import GGX_A, GGX_B, make_client
from _http_support import compare_request as _compare
from _http_support import error_detail as _detail


def test_saturated_gives_503(http_settings):
    with make_client(http_settings, workers=1, max_queue=0) as c:
        pool = c.app.state.service.pool
        pool.pending = pool.capacity  # every slot taken
        try:
            r = _compare(c)
            assert _detail(r, 503)
            assert int(r.headers["Retry-After"]) >= 1
            assert c.post("/v1/render", json={"brdf": GGX_A}).status_code == 503
        finally:
            pool.pending = 0
        assert _compare(c).status_code == 200


def test_work_pool_bounded():
    from brdfdiff.http.runtime import Saturated, WorkPool

    pool = WorkPool(workers=1, max_queue=1)
    gate = threading.Event()

    async def scenario():
        first = asyncio.ensure_future(pool.run(gate.wait, 10))
        second = asyncio.ensure_future(pool.run(lambda: 2))
        await asyncio.sleep(0.05)
        with pytest.raises(Saturated) as info:
            await pool.run(lambda: 3)
        assert info.value.retry_after >= 1
        gate.set()
        return await first, await second

    try:
        assert asyncio.run(scenario()) == (True, 2)
    finally:
        pool.shutdown()


def test_work_pool_prefers_worker_0_and_runs_jobs_side_by_side():
    import numba

    from brdfdiff.http.runtime import WorkPool

    cores = numba.config.NUMBA_NUM_THREADS
    pool = WorkPool(workers=3, max_queue=4, cores=cores)

    def name():
        return threading.current_thread().name, numba.get_num_threads()

    async def scenario():
        # three at once: three workers, each job on its own thread
        barrier = threading.Barrier(3, timeout=10)

        def meet():
            barrier.wait()
            return name()

        together = await asyncio.gather(*(pool.run(meet) for _ in range(3)))
        # then one client's jobs, one after another, with every worker idle: always worker 0
        # with every core, not the worker that has waited longest
        alone = [await pool.run(name) for _ in range(12)]
        # an exception reaches the awaiting caller, and the worker carries on
        with pytest.raises(ZeroDivisionError):
            await pool.run(lambda: 1 / 0)
        return alone, together, await pool.run(lambda: 7)

    try:
        alone, together, after = asyncio.run(scenario())
    finally:
        pool.shutdown()
    assert set(alone) == {("brdfdiff_0", cores)}
    # side by side: three threads; the others never start a multi-thread OpenMP team
    assert {n for n, _ in together} == {"brdfdiff_0", "brdfdiff_1", "brdfdiff_2"}
    assert all(t == 1 for n, t in together if n != "brdfdiff_0")
    assert after == 7


def test_work_pool_shutdown_cancels_waiting_jobs():
    from brdfdiff.http.runtime import WorkPool

    pool = WorkPool(workers=1, max_queue=2)
    gate = threading.Event()

    async def scenario():
        running = asyncio.ensure_future(pool.run(gate.wait, 10))
        waiting = asyncio.ensure_future(pool.run(lambda: "never"))
        await asyncio.sleep(0.05)
        threading.Timer(0.1, gate.set).start()
        await asyncio.get_running_loop().run_in_executor(None, pool.shutdown)
        return await running, await asyncio.gather(waiting, return_exceptions=True)

    ran, (waited,) = asyncio.run(scenario())
    assert ran is True and isinstance(waited, asyncio.CancelledError)


def _kept(ref, test, ref_display, test_display):
    """A kept surface: a SurfaceResult with images and no metrics."""
    from brdfdiff.results import SurfaceResult

    return SurfaceResult(name="s", metrics={}, metric_info={}, maps={}, reference_linear=ref,
                         test_linear=test, reference_display=ref_display,
                         test_display=test_display, timings_ms={}, table={})


def test_result_store_bounds(monkeypatch):
    from brdfdiff.http import runtime

    now = [1000.0]
    monkeypatch.setattr(runtime.time, "monotonic", lambda: now[0])
    store = runtime.ResultStore(capacity=2, ttl_s=10, max_bytes=10**9)

    def item(i):
        z = np.zeros((2, 2, 3), np.float32)
        return runtime.StoredResult(id=str(i), document={}, surfaces={
            "s": _kept(z, z, z.astype(np.uint8), z.astype(np.uint8))})

    for i in range(3):
        store.put(item(i))
    assert store.get("0") is None and store.get("1") and store.get("2")
    now[0] += 11
    assert store.get("2") is None and len(store) == 0
    small = runtime.ResultStore(capacity=10, ttl_s=10, max_bytes=100)
    small.put(item(0))
    small.put(item(1))
    assert small.get("0") is None and small.get("1")  # over the byte budget


def test_result_store_image_window():
    from brdfdiff.http import runtime

    z = np.zeros((4, 4, 3), np.float32)

    def item(i):
        return runtime.StoredResult(id=str(i), document={"i": i}, recipe={"i": i}, surfaces={
            "s": _kept(z, z, z, z)})

    per_item = item(0).nbytes()
    store = runtime.ResultStore(capacity=5, ttl_s=100, max_bytes=10**9, image_capacity=2)
    for i in range(4):
        store.put(item(i))
    # all four documents kept; only the two newest hold images, and the byte count says so
    assert [store.get(str(i)).document["i"] for i in range(4)] == [0, 1, 2, 3]
    assert [store.get(str(i)).surfaces is None for i in range(4)] == [True, True, False, False]
    assert store._bytes == 2 * per_item
    store.put(item(0))  # a result put again (recomputed images) joins the window anew
    assert store.get("0").surfaces is not None and store.get("2").surfaces is None
    assert store._bytes == 2 * per_item and len(store) == 4
    zero = runtime.ResultStore(capacity=5, ttl_s=100, max_bytes=10**9, image_capacity=0)
    zero.put(item(9))
    assert zero.get("9").surfaces is None and zero._bytes == 0


# ------------------------------------------------------------------------------ security
def test_token_required_for_post(http_settings):
    with make_client(http_settings, token="s3cret") as c:
        for url, body in (("/v1/compare", {"reference": GGX_A, "test": GGX_B}),
                          ("/v1/render", {"brdf": GGX_A})):
            r = c.post(url, json=body)
            assert "bearer token" in _detail(r, 401)
            assert r.headers["www-authenticate"] == "Bearer"
            bad = c.post(url, json=body, headers={"Authorization": "Bearer nope"})
            assert bad.status_code == 401
            basic = c.post(url, json=body, headers={"Authorization": "Basic czNjcmV0"})
            assert basic.status_code == 401
            ok = c.post(url, json=body, headers={"Authorization": "Bearer s3cret"})
            assert ok.status_code == 200, ok.text
        assert c.get("/v1/health").status_code == 200  # GET stays open
        assert c.get("/v1/models").status_code == 200


def test_token_checked_before_body(http_settings):
    with make_client(http_settings, token="t") as c:
        r = c.post("/v1/compare", content=b"{bad", headers={"Content-Type": "application/json"})
        assert r.status_code == 401


def test_cors(http_settings):
    origin = {"Origin": "http://example.org"}
    with make_client(http_settings) as c:
        assert "access-control-allow-origin" not in c.get("/v1/health", headers=origin).headers
    with make_client(http_settings, cors_origins=("http://example.org",)) as c:
        r = c.get("/v1/health", headers=origin)
        assert r.headers["access-control-allow-origin"] == "http://example.org"
        pre = c.options("/v1/compare", headers={**origin, "Access-Control-Request-Method": "POST"})
        assert pre.status_code == 200
        other = c.get("/v1/health", headers={"Origin": "http://evil.example"})
        assert "access-control-allow-origin" not in other.headers


def test_settings_from_env(tmp_path):
    from brdfdiff.http import Settings

    env = {"BRDFDIFF_TABLES": str(tmp_path), "BRDFDIFF_TOKEN": "tok",
           "BRDFDIFF_CORS_ORIGINS": "http://a, http://b", "BRDFDIFF_MAX_UPLOAD_MB": "2",
           "BRDFDIFF_WORKERS": "3", "BRDFDIFF_MAX_QUEUE": "5", "BRDFDIFF_RESULTS": "7",
           "BRDFDIFF_RESULT_TTL_S": "60", "BRDFDIFF_DEFAULT_RESOLUTION": "320x240",
           "BRDFDIFF_REFERENCE_CACHE_MB": "0"}
    s = Settings.from_env(env)
    assert s.tables == tmp_path and s.token == "tok"
    assert s.cors_origins == ("http://a", "http://b")
    assert s.max_upload_bytes == 2 * 1024 * 1024 and s.workers == 3 and s.max_queue == 5
    assert s.result_capacity == 7 and s.result_ttl_s == 60
    assert s.default_resolution == (320, 240) and s.reference_cache_bytes == 0
    assert Settings.from_env({}, workers=1).workers == 1
    assert Settings.from_env({}).reference_cache_bytes == 256 * 1024 * 1024
    with pytest.raises(ValueError, match="reference_cache_bytes"):
        Settings.from_env({"BRDFDIFF_REFERENCE_CACHE_MB": "-1"})
    with pytest.raises(ValueError, match="BRDFDIFF_REFERENCE_CACHE_MB"):
        Settings.from_env({"BRDFDIFF_REFERENCE_CACHE_MB": "inf"})
    d = Settings.from_env({})
    assert d.token is None and d.cors_origins == () and d.max_upload_bytes == 64 * 1024 * 1024
    with pytest.raises(ValueError, match="BRDFDIFF_WORKERS"):
        Settings.from_env({"BRDFDIFF_WORKERS": "many"})
    with pytest.raises(ValueError, match="BRDFDIFF_DEFAULT_RESOLUTION"):
        Settings.from_env({"BRDFDIFF_DEFAULT_RESOLUTION": "huge"})
    with pytest.raises(ValueError, match="allowed"):
        Settings(default_resolution=(7, 7))


def test_reference_cache_changes_no_value(http_settings, client):
    """The same compares on a server without the reference cache give the same document."""
    body = {"reference": {"model": "ggx", "params": {"alpha_x": 0.2}},
            "test": {"model": "ggx", "params": {"alpha_x": 0.3}},
            "metrics": ["rmse", "delta_e2000", "ssim", "c_ssim", "flip"],
            "surfaces": ["surface2"]}  # about the cache: the paper's surface, named
    with make_client(http_settings.with_(reference_cache_bytes=0)) as off:
        for ax in (0.3, 0.4):  # the second request reuses the reference on `client`
            body["test"]["params"]["alpha_x"] = ax
            a, b = client.post("/v1/compare", json=body), off.post("/v1/compare", json=body)
            assert a.status_code == b.status_code == 200
            assert a.json()["surfaces"]["surface2"]["metrics"] == \
                b.json()["surfaces"]["surface2"]["metrics"]


def test_a_router_runs_on_its_own_app(http_settings):
    """A router is usable without create_app: its state comes from the dependency, which a
    test (or an embedding application) provides."""
    from fastapi import FastAPI
    from fastapi.testclient import TestClient

    from brdfdiff.http.app import create_app
    from brdfdiff.http.deps import get_service
    from brdfdiff.http.routers import materials, service

    full = create_app(http_settings)
    app = FastAPI()
    app.include_router(service.router)
    app.include_router(materials.router)
    app.dependency_overrides[get_service] = lambda: full.state.service
    with TestClient(app) as c:
        assert c.get("/v1/health").json()["status"] == "ok"
        names = {m["name"] for m in c.get("/v1/models").json()}
        assert "ggx" in names
        assert c.get("/v1/compare").status_code == 404  # not included here
