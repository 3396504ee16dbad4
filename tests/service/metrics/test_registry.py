"""compute_metrics: identity, monotonicity, region, errors, reproducibility info."""

import numpy as np
import pytest
from scipy import ndimage

from brdfdiff.display import DisplaySettings
from brdfdiff.metrics import DEFAULT_METRICS, METRICS, MetricContext
from brdfdiff.metrics import compute_metrics as _compute
from brdfdiff.metrics.color import delta_e2000_map, srgb_to_lab
from brdfdiff.metrics.ssim import MS_SSIM_WEIGHTS

ALL = [m for m, spec in METRICS.items() if spec.available() and spec.input != "brdf"]


def compute_metrics(ref, test, mask, names=DEFAULT_METRICS, region="image", display=None):
    ctx = MetricContext(ref, test, mask, region, display or DisplaySettings())
    return _compute(ctx, names)


# --- independent references, written from the papers in plain numpy / scipy.ndimage -------

_R = 5  # 11 x 11 window: int(3.5 * 1.5 + 0.5)


def _gauss(img):
    return ndimage.gaussian_filter(np.asarray(img, np.float64), 1.5, mode="reflect",
                                   truncate=3.5)


def cid_independent(lab1, lab2, mask=None):
    """CID of Lissner et al. (2013), CID_advanced.m defaults, CIELAB, no S-CIELAB."""
    c = (0.002, 0.1, 0.1, 0.002, 0.008)
    L1, a1, b1 = (lab1[..., k].astype(np.float64) for k in range(3))
    L2, a2, b2 = (lab2[..., k].astype(np.float64) for k in range(3))
    C1, C2 = np.hypot(a1, b1), np.hypot(a2, b2)
    dH = np.sqrt(np.maximum((a1 - a2) ** 2 + (b1 - b2) ** 2 - (C1 - C2) ** 2, 0))
    mu1, mu2 = _gauss(L1), _gauss(L2)
    v1 = np.maximum(_gauss(L1 * L1) - mu1 ** 2, 0)
    v2 = np.maximum(_gauss(L2 * L2) - mu2 ** 2, 0)
    v12 = _gauss(L1 * L2) - mu1 * mu2
    s1, s2 = np.sqrt(v1), np.sqrt(v2)
    idf = [1 / (c[0] * (mu1 - mu2) ** 2 + 1),
           (c[1] + 2 * s1 * s2) / (c[1] + v1 + v2),
           (c[2] + v12) / (c[2] + s1 * s2),
           1 / (c[3] * (_gauss(C1) - _gauss(C2)) ** 2 + 1),
           1 / (c[4] * _gauss(dH) ** 2 + 1)]
    valid = np.zeros(L1.shape, bool)
    valid[_R:-_R, _R:-_R] = True
    if mask is not None:
        valid &= mask
    return 1 - np.prod([m[valid].mean() for m in idf])


def ms_ssim_independent(x, y, mask=None):
    """MS-SSIM of Wang, Simoncelli, Bovik (2003), eq. (7): five scales, 2x2 mean + decimation
    (odd sizes padded symmetrically), cs at scales 1..4, full SSIM at scale 5."""
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    m = None if mask is None else mask.astype(np.float64)
    vals = []
    for j in range(5):
        mx, my = _gauss(x), _gauss(y)
        vx, vy, vxy = _gauss(x * x) - mx ** 2, _gauss(y * y) - my ** 2, _gauss(x * y) - mx * my
        cs = (2 * vxy + c2) / (vx + vy + c2)
        s = (2 * mx * my + c1) / (mx ** 2 + my ** 2 + c1) * cs
        sel = np.zeros(x.shape, bool)
        sel[_R:-_R, _R:-_R] = True
        if m is not None:
            sel &= m >= 0.5
        vals.append((s if j == 4 else cs)[sel].mean())

        def down(a):
            a = np.pad(a, ((0, a.shape[0] % 2), (0, a.shape[1] % 2)), mode="symmetric")
            return a.reshape(a.shape[0] // 2, 2, a.shape[1] // 2, 2).mean(axis=(1, 3))

        x, y = down(x), down(y)
        m = None if m is None else down(m)
    return float(np.prod(np.clip(vals, 0, None) ** np.array([0.0448, 0.2856, 0.3001, 0.2363,
                                                              0.1333])))


def _scene(shape=(192, 200)):
    rng = np.random.default_rng(7)
    img = ndimage.gaussian_filter(rng.random(shape + (3,)), (3, 3, 0)) * 2.0
    img += np.linspace(0, 1, shape[1])[None, :, None]
    mask = np.zeros(shape, bool)
    mask[20:-20, 25:-25] = True
    img[~mask] = 0.0
    return img.astype(np.float32), mask


def test_identical_images():
    img, mask = _scene()
    r = compute_metrics(img, img.copy(), mask, ALL)
    v = r["values"]
    assert v["rmse"] == 0 and v["rmse_display"] == 0 and v["psnr"] == float("inf")
    for k in ("delta_e76", "delta_e2000", "delta_e_itp", "flip", "flip_hdr", "c_ssim"):
        assert v[k] == pytest.approx(0.0, abs=1e-9), k
    assert v["ssim"] == pytest.approx(1.0, abs=1e-6)
    assert v["ms_ssim"] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("kind", ["noise", "blur"])
def test_metrics_move_with_degradation(kind):
    img, mask = _scene()
    rng = np.random.default_rng(1)
    noise = rng.standard_normal(img.shape).astype(np.float32)
    seq = []
    for s in (0.5, 1.0, 2.0, 4.0):
        if kind == "noise":
            t = np.maximum(img + 0.02 * s * noise, 0)
        else:
            t = ndimage.gaussian_filter(img, (s, s, 0))
        seq.append(compute_metrics(img, t, mask, ALL)["values"])
    for name in ALL:
        vals = [v[name] for v in seq]
        sign = 1 if METRICS[name].direction == "lower" else -1
        diffs = sign * np.diff(vals)
        assert np.all(diffs > 0), (name, kind, vals)


def test_region_lit_and_default_and_info():
    img, mask = _scene()
    t = img * 1.1
    r_img = compute_metrics(img, t, mask)
    r_lit = compute_metrics(img, t, mask, region="lit")
    assert set(DEFAULT_METRICS) <= set(r_img["values"])
    # background pixels are identical, so restricting to lit pixels raises RMSE
    assert r_lit["values"]["rmse"] > r_img["values"]["rmse"]
    d = r_img["values"]["delta_e2000"]
    assert r_img["values"]["delta_e2000_p95"] >= d and r_img["values"]["delta_e2000_max"] >= d
    info = r_img["metrics"]["psnr"]
    assert info["direction"] == "higher" and info["data_range"] == 1.0
    assert info["exposure_scale"] == r_img["display"]["exposure_scale"]
    assert r_img["region"] == "image" and r_lit["region"] == "lit"
    fixed = compute_metrics(img, t, mask, ["rmse_display"], display=DisplaySettings(exposure=0.5))
    assert fixed["display"]["exposure_scale"] == 0.5


def test_shared_lab_consistent_with_standalone():
    img, mask = _scene()
    t = np.maximum(img * 0.9 + 0.01, 0)
    r = compute_metrics(img, t, mask, ["delta_e2000", "c_ssim"])
    from brdfdiff.display import to_display

    a, b, _ = to_display(img, t, mask)
    la, lb = srgb_to_lab(a), srgb_to_lab(b)
    assert r["values"]["delta_e2000"] == pytest.approx(float(delta_e2000_map(la, lb).mean()),
                                                       rel=1e-6)
    # C-SSIM against the independent CID (float64 moments; ours are float32)
    assert r["values"]["c_ssim"] == pytest.approx(cid_independent(la, lb), abs=2e-5)


@pytest.mark.parametrize("region", ["image", "lit"])
def test_c_ssim_and_ms_ssim_against_independent_implementations(region):
    img, mask = _scene((200, 210))
    rng = np.random.default_rng(5)
    sel = mask if region == "lit" else None
    assert tuple(MS_SSIM_WEIGHTS) == (0.0448, 0.2856, 0.3001, 0.2363, 0.1333)
    for t in (np.maximum(img + 0.03 * rng.standard_normal(img.shape), 0),
              ndimage.gaussian_filter(img, (1.5, 1.5, 0)) * 1.05):
        ctx = MetricContext(img, t.astype(np.float32), mask, region)
        v = _compute(ctx, ["c_ssim", "ms_ssim"])["values"]
        la, lb = ctx.lab
        y1, y2 = ctx.luma
        assert 0.0 < v["c_ssim"] and v["ms_ssim"] < 1.0
        # C-SSIM: our window moments are float32 (E[L^2] - mu^2 cancels on smooth images;
        # measured 3.4e-4 on the blurred pair, 2e-5 on the noisy one)
        assert v["c_ssim"] == pytest.approx(cid_independent(la, lb, sel), abs=1e-3)
        assert v["ms_ssim"] == pytest.approx(ms_ssim_independent(y1, y2, sel), abs=1e-5)


def test_errors():
    img, mask = _scene()
    with pytest.raises(ValueError, match="metrics: unknown metric .nope.; valid: rmse"):
        compute_metrics(img, img, mask, ["nope"])
    with pytest.raises(ValueError, match="shape mismatch"):
        compute_metrics(img, img[:-1], mask)
    bad = img.copy()
    bad[3, 3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        compute_metrics(img, bad, mask)
    with pytest.raises(ValueError, match="region"):
        compute_metrics(img, img, mask, region="foo")
    with pytest.raises(ValueError, match="mask"):
        compute_metrics(img, img, None, region="lit")


def test_vdp_skipped_cleanly():
    img, mask = _scene()
    try:
        import cvvdp  # noqa: F401
        pytest.skip("cvvdp installed")
    except ImportError:
        pass
    r = compute_metrics(img, img, mask, ["rmse", "vdp"])
    assert "vdp" in r["skipped"] and "cvvdp" in r["skipped"]["vdp"]
    assert "vdp" not in r["values"]
