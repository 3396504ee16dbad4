"""The engine's reference cache: identical results, hits for a repeated reference, safe keys."""

import numpy as np
import pytest

from brdfdiff.brdf import parse_material, read_utia, write_utia
from brdfdiff.brdf.base import BRDF
from brdfdiff.display import DisplaySettings
from brdfdiff.engine import compare
from brdfdiff.metrics import MetricContext, PreparedReference, compute_metrics
from brdfdiff.reference_cache import ReferenceCache
from brdfdiff.table_store import TableStore

SIZE = (160, 120)
ALL = ["rmse", "psnr", "rmse_display", "delta_e76", "delta_e2000", "ssim", "c_ssim", "flip",
       "flip_hdr"]  # every metric but ms_ssim (needs 176 px) and the optional vdp
MAPS = ["delta_e2000", "ssim", "flip", "abs_diff"]


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return TableStore(directory=tmp_path_factory.mktemp("store"))


def ggx(ax, ay=0.3, f0=0.04):
    return parse_material({"model": "ggx", "params": {"alpha_x": ax, "alpha_y": ay, "f0": f0}})


def _run(ref, test, store, cache, **kw):
    kw.setdefault("surfaces", ["surface2", "surface2-stack2"])
    kw.setdefault("blind_spot", False)  # counted apart: test_blind_spot_reference_side_is_kept
    return compare(ref, test, resolution=SIZE, metrics=ALL, maps=MAPS, store=store,
                   reference_cache=cache, **kw)


def _untimed(result):
    doc = result.to_json()["surfaces"]
    for s in doc.values():
        s.pop("timings_ms")
    return doc


def _assert_same(a, b):
    assert _untimed(a) == _untimed(b)
    for name, sa in a.surfaces.items():
        sb = b.surfaces[name]
        assert sa.metrics == sb.metrics  # exact: the cache changes no bit
        for m in sa.maps:
            np.testing.assert_array_equal(sa.maps[m], sb.maps[m])
        np.testing.assert_array_equal(sa.reference_display, sb.reference_display)
        np.testing.assert_array_equal(sa.test_display, sb.test_display)


def test_cached_results_equal_uncached_ones_and_hit(store):
    cache = ReferenceCache()
    ref = ggx(0.1)
    first = _run(ref, ggx(0.2), store, cache)
    views = 1 + 2  # surface2 and the two views of the stack
    assert (cache.hits, cache.misses, len(cache)) == (0, views, views)
    for ax in (0.2, 0.35):  # a fresh but equal reference object hits; the test changes
        cached = _run(ggx(0.1), ggx(ax), store, cache)
        uncached = _run(ggx(0.1), ggx(ax), store, ReferenceCache(0))
        _assert_same(cached, uncached)
    assert cache.hits == 2 * views and cache.misses == views
    _assert_same(first, _run(ref, ggx(0.2), store, ReferenceCache(0)))
    lit = _run(ref, ggx(0.3), store, cache, region="lit")
    _assert_same(lit, _run(ref, ggx(0.3), store, ReferenceCache(0), region="lit"))


def test_key_covers_the_reference_the_table_and_the_display(store):
    cache = ReferenceCache()
    kw = dict(surfaces=["surface1"], metrics=["delta_e2000"], resolution=SIZE, store=store,
              reference_cache=cache, blind_spot=False)
    base = compare(ggx(0.1), ggx(0.2), **kw)
    compare(ggx(0.1, f0=0.05), ggx(0.2), **kw)
    compare(ggx(0.1), ggx(0.2), display=DisplaySettings(exposure=2.0), **kw)
    compare(ggx(0.1), ggx(0.2), **{**kw, "surfaces": ["surface3"]})
    assert cache.misses == 4 and cache.hits == 0
    again = compare(ggx(0.1), ggx(0.2), **kw)
    assert cache.hits == 1 and again.surfaces["surface1"].metrics == base.surfaces[
        "surface1"].metrics


def test_measured_files_key_on_bytes_and_reading_options(tmp_path):
    path = tmp_path / "m.bin"
    write_utia(path, ggx(0.3))
    linear, srgb, again = read_utia(path), read_utia(path, "srgb"), read_utia(path)
    assert linear.cache_key() == again.cache_key()
    assert linear.cache_key() != srgb.cache_key()
    write_utia(path, ggx(0.31))
    assert read_utia(path).cache_key() != linear.cache_key()


class _Opaque(BRDF):
    """A BRDF without a cache key (the default): never cached."""

    name = "opaque"

    def evaluate(self, theta_i, phi_i, theta_o, phi_o):
        return ggx(0.2).evaluate(theta_i, phi_i, theta_o, phi_o)

    def describe(self):
        return {"name": self.name}


def test_brdfs_without_a_key_are_not_cached(store):
    cache = ReferenceCache()
    for _ in range(2):
        r = compare(_Opaque(), ggx(0.2), surfaces=["surface2"], resolution=SIZE, store=store,
                    reference_cache=cache)
    assert len(cache) == 0 and cache.hits == 0
    assert r.surfaces["surface2"].metrics["rmse"] == 0.0  # evaluates like ggx(0.2)
    lobes = parse_material({"lobes": [{"model": "lambert", "params": {}},
                                      {"model": "ggx", "params": {"alpha_x": 0.2}}]})
    assert lobes.cache_key() is not None


def test_lru_eviction_by_bytes():
    class Item:
        def __init__(self, n):
            self.n = n

        def nbytes(self):
            return self.n

    cache = ReferenceCache(max_bytes=100)
    for k in "abc":
        cache.get(k, lambda: Item(40))
    assert len(cache) == 2 and cache.nbytes == 80  # "a" evicted
    cache.get("b", lambda: Item(1))  # hit: refreshes "b"
    cache.get("d", lambda: Item(40))
    assert cache.get("b", lambda: None).n == 40  # kept, and not replaced by the second get
    fresh = Item(2)
    assert cache.get("c", lambda: fresh) is fresh  # "c" was the least recently used: evicted
    huge = cache.get("e", lambda: Item(500))
    assert huge.n == 500 and cache.nbytes <= 100  # returned, not kept
    with pytest.raises(ValueError):
        ReferenceCache(-1)


def test_prepared_reference_is_read_only_and_matches_a_fresh_context():
    rng = np.random.default_rng(2)
    ref = rng.random((180, 190, 3)).astype(np.float32)
    test = (ref * 1.1).astype(np.float32)
    mask = rng.random((180, 190)) < 0.7
    prepared = PreparedReference(ref, mask, DisplaySettings())
    names = ALL + ["ms_ssim"]
    a = compute_metrics(MetricContext.from_prepared(prepared, test), names)
    b = compute_metrics(MetricContext(ref, test, mask), names)
    assert a["values"] == b["values"] and a["display"] == b["display"]
    with pytest.raises(ValueError):
        prepared.linear[0, 0, 0] = 1.0
    with pytest.raises(ValueError, match="shape mismatch"):
        MetricContext.from_prepared(prepared, test[:-1])
    bad = test.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="test image contains NaN"):
        MetricContext.from_prepared(prepared, bad)


def test_lazy_path_without_cielab_metrics_matches():
    """Metrics that need only the display or luma take the lazy path: identical images give
    SSIM exactly 1, and the values equal a fresh context's."""
    rng = np.random.default_rng(4)
    ref = rng.random((60, 70, 3)).astype(np.float32)
    mask = rng.random((60, 70)) < 0.8
    prepared = PreparedReference(ref, mask, DisplaySettings())
    same = compute_metrics(MetricContext.from_prepared(prepared, ref.copy()),
                           ["ssim", "psnr", "flip"])
    assert same["values"]["ssim"] == 1.0 and same["values"]["flip"] == 0.0
    test = (ref * 0.9).astype(np.float32)
    for names in (["ssim"], ["rmse_display", "psnr", "flip"]):
        a = compute_metrics(MetricContext.from_prepared(prepared, test), names)
        assert a["values"] == compute_metrics(MetricContext(ref, test, mask), names)["values"]


def test_subclass_overriding_evaluate_is_shaded_through_it(store):
    from brdfdiff.brdf.models import GGX

    class Doubled(GGX):
        def evaluate(self, theta_i, phi_i, theta_o, phi_o):
            return 2.0 * super().evaluate(theta_i, phi_i, theta_o, phi_o)

    cache = ReferenceCache()
    base = GGX(alpha_x=0.2, alpha_y=0.2)
    r = compare(Doubled(alpha_x=0.2, alpha_y=0.2), base, surfaces=["surface2"], resolution=SIZE,
                metrics=["rmse"], store=store, reference_cache=cache, blind_spot=False)
    assert r.surfaces["surface2"].metrics["rmse"] > 0  # not shaded as plain GGX
    r = compare(base, base, surfaces=["surface2"], resolution=SIZE, metrics=["rmse"],
                store=store, reference_cache=cache, blind_spot=False)
    assert r.surfaces["surface2"].metrics["rmse"] == 0  # no cache entry shared with Doubled
    assert cache.misses == 2


def test_shared_exposure_record_is_not_aliased():
    rng = np.random.default_rng(6)
    ref = rng.random((40, 40, 3)).astype(np.float32)
    prepared = PreparedReference(ref, None, DisplaySettings())
    a = compute_metrics(MetricContext.from_prepared(prepared, ref), ["rmse_display"])["display"]
    for value in a.values():
        if isinstance(value, list):
            value.append("changed")
    b = compute_metrics(MetricContext.from_prepared(prepared, ref), ["rmse_display"])["display"]
    assert all("changed" not in v for v in b.values() if isinstance(v, list))



def test_blind_spot_reference_side_is_kept_once_per_reference(store):
    """The blind-spot integral's reference side is one cache entry per reference (whatever
    the surfaces), reused by the next compare, and changes no value."""
    cache = ReferenceCache()
    first = _run(ggx(0.1), ggx(0.2), store, cache, blind_spot=True)
    views = 1 + 2
    assert (cache.hits, cache.misses) == (0, views + 1)
    again = _run(ggx(0.1), ggx(0.3), store, cache, blind_spot=True)
    assert cache.hits == views + 1
    cold = _run(ggx(0.1), ggx(0.3), store, ReferenceCache(0), blind_spot=True)
    for name in again.surfaces:
        assert (again.surfaces[name].blind_spot.to_json()
                == cold.surfaces[name].blind_spot.to_json())
    assert first.surfaces["surface2"].blind_spot.visible_fraction > 0
