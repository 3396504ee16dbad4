"""FLIP image-difference evaluator (LDR and HDR), numba/numpy implementation.

Re-implementation of the algorithms of

* Andersson, Nilsson, Akenine-Möller, Oskarsson, Åström, Fairchild,
  "FLIP: A Difference Evaluator for Alternating Images", Proc. ACM Comput.
  Graph. Interact. Tech. 3(2), HPG 2020 (LDR-FLIP), and
* Andersson, Nilsson, Shirley, Akenine-Möller, "Visualizing Errors in
  Rendered High Dynamic Range Images", Eurographics 2021 short papers
  (HDR-FLIP),

written to reproduce NVIDIA's ``flip-evaluator`` (tested against v1.7):

colour pipeline
    sRGB -> linear RGB -> YCxCz (eq. 1 of the 2020 paper, white = XYZ of
    RGB(1,1,1)); CSF filtering per opponent channel with the Gaussian sums
    of eq. (2)-(3) (A: a1=1, b1=0.0047; RG: a1=1, b1=0.0053; BY: a1=34.1,
    b1=0.04, a2=13.5, b2=0.025; kernel radius ceil(3 sqrt(0.04/(2 pi^2)) ppd),
    edge-replicated borders); back to linear RGB, clamped to [0,1];
    CIELAB + Hunt adjustment (a, b scaled by 0.01 L); HyAB distance
    ``|ΔL| + ||Δab||``; ``ΔE_c = (HyAB)^0.7`` remapped with pc = 0.4,
    pt = 0.95 against the green/blue maximum (eq. 4-5).
feature pipeline
    Edge (1st derivative) and point (2nd derivative) Gaussian detectors,
    sigma = 0.5 * 0.082 * ppd, radius ceil(3 sigma), positive / negative
    weights normalised to +1 / -1, on Y of YCxCz mapped to [0, 1];
    ``ΔE_f = (max(|‖e_r‖-‖e_t‖|, |‖p_r‖-‖p_t‖|) / sqrt(2))^0.5`` (eq. 6-8).
final
    ``FLIP = ΔE_c ^ (1 - ΔE_f)`` per pixel.
HDR-FLIP
    For exposures c_i evenly spaced in [start, stop] (count
    ``max(2, ceil(stop - start))``): ACES-fitted tone map of ``2^c_i x``
    (Narkowicz 2016 coefficients with the 0.6 pre-exposure), clamped to
    [0, 1], linear -> YCxCz, LDR-FLIP; the per-pixel maximum over exposures.

All filters are separable (the BY filter is a sum of two separable
Gaussians), as in flip-evaluator >= 1.2.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from brdfdiff.display import check_images
from brdfdiff.errors import InvalidInput
from brdfdiff.infra.kernel_cache import kernel
from brdfdiff.lut import srgb_decode_unit

from ._filters import NEAREST, hpass, sep_filter, vpass
from .color import _flab as _flab_lut

__all__ = ["flip_ldr", "flip_hdr", "auto_exposures", "num_exposures", "DEFAULT_PPD"]

#: Pixels per degree: 0.7 m from a 0.7 m wide 3840-pixel display (flip-evaluator default).
DEFAULT_PPD = float(0.7 * 3840 / 0.7 * np.pi / 180)

QC, QF, PC, PT = 0.7, 0.5, 0.4, 0.95

# linear RGB (sRGB primaries) <-> XYZ matrices of the FLIP reference code
_RGB2XYZ = np.array(
    [
        [10135552 / 24577794, 8788810 / 24577794, 4435075 / 24577794],
        [2613072 / 12288897, 8788810 / 12288897, 887015 / 12288897],
        [1425312 / 73733382, 8788810 / 73733382, 70074185 / 73733382],
    ]
)
_XYZ2RGB = np.array(
    [
        [3.241003275, -1.537398934, -0.498615861],
        [-0.969224334, 1.875930071, 0.041554224],
        [0.055639423, -0.204011202, 1.057148933],
    ]
)
_WHITE = _RGB2XYZ.sum(axis=1)


def _validate(ref, test, ldr: bool):
    ref, test, _ = check_images(ref, test)
    for name, a in (("reference", ref), ("test", test)):
        if ldr and (a.min() < 0.0 or a.max() > 1.0):
            raise InvalidInput(f"LDR-FLIP: {name} values must lie in [0, 1]")
        if not ldr and a.min() < 0.0:
            raise InvalidInput(f"HDR-FLIP: {name} values must be non-negative")
    return ref.astype(np.float32), test.astype(np.float32)


def _csf_kernels(ppd: float):
    """1-D parts of the CSF filters: list per channel of (weight, kernel)."""
    params = {
        "A": ((1.0, 0.0047), (0.0, 1e-5)),
        "RG": ((1.0, 0.0053), (0.0, 1e-5)),
        "BY": ((34.1, 0.04), (13.5, 0.025)),
    }
    bmax = max(b for p in params.values() for _, b in p)
    r = int(math.ceil(3.0 * math.sqrt(bmax / (2.0 * math.pi**2)) * ppd))
    x = np.arange(-r, r + 1) / ppd
    out = {}
    for ch, comps in params.items():
        parts = []
        for a, b in comps:
            if a == 0.0:
                continue
            e = np.exp(-(math.pi**2) * x * x / b)
            parts.append((a * math.sqrt(math.pi / b) * e.sum() ** 2, e / e.sum()))
        total = sum(w for w, _ in parts)
        out[ch] = [(w / total, k) for w, k in parts]
    return out


def _feature_kernels(ppd: float):
    sd = 0.5 * 0.082 * ppd
    r = int(math.ceil(3.0 * sd))
    x = np.arange(-r, r + 1, dtype=np.float64)
    g = np.exp(-(x * x) / (2.0 * sd * sd))
    gn = g / g.sum()
    d1 = -x * g
    d2 = (x * x / (sd * sd) - 1.0) * g
    # positive weights -> sum 1, negative -> sum -1 (2-D sums factor as 1-D sums * sum(g))
    d1 = np.where(d1 > 0, d1 / d1[d1 > 0].sum(), d1 / -d1[d1 < 0].sum())
    d2 = np.where(d2 > 0, d2 / d2[d2 > 0].sum(), d2 / -d2[d2 < 0].sum())
    return gn, d1, d2


_CACHE: dict = {}


def _kernels(ppd: float):
    key = round(float(ppd), 9)
    if key not in _CACHE:
        _CACHE[key] = (_csf_kernels(ppd), _feature_kernels(ppd))
    return _CACHE[key]


@kernel(parallel=True, fastmath=True)
def _to_ycxcz(img, srgb, exposure_scale, tonemap, m, white_inv, out):
    # img (H, W, 3) -> out (3, H, W) = Y, Cx, Cz
    h, w = img.shape[:2]
    k0, k1, k3, k4, k5 = 0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14
    for i in nb.prange(h):
        for j in range(w):
            r = img[i, j, 0]
            g = img[i, j, 1]
            b = img[i, j, 2]
            if tonemap:
                r = r * exposure_scale
                g = g * exposure_scale
                b = b * exposure_scale
                r = min(max((k0 * r * r + k1 * r) / (k3 * r * r + k4 * r + k5), 0.0), 1.0)
                g = min(max((k0 * g * g + k1 * g) / (k3 * g * g + k4 * g + k5), 0.0), 1.0)
                b = min(max((k0 * b * b + k1 * b) / (k3 * b * b + k4 * b + k5), 0.0), 1.0)
            if srgb:  # sRGB decode from a table (interpolation error < 3e-8, see .color)
                r = srgb_decode_unit(np.float32(r))
                g = srgb_decode_unit(np.float32(g))
                b = srgb_decode_unit(np.float32(b))
            x = (m[0, 0] * r + m[0, 1] * g + m[0, 2] * b) * white_inv[0]
            y = (m[1, 0] * r + m[1, 1] * g + m[1, 2] * b) * white_inv[1]
            z = (m[2, 0] * r + m[2, 1] * g + m[2, 2] * b) * white_inv[2]
            out[0, i, j] = 116.0 * y - 16.0
            out[1, i, j] = 500.0 * (x - y)
            out[2, i, j] = 200.0 * (y - z)


@kernel(inline="always")
def _flab(t):
    # CIE f(t) with the FLIP reference's limit (6/29)^3; the cube root from a table plus one
    # Newton step (relative error < 1e-7, see .color); inputs are clamped RGB, so t <= ~1.
    return _flab_lut(np.float32(t))


@kernel(inline="always")
def _opp_to_hunt_lab(Y, Cx, Cz, white, xyz2rgb, rgb2xyz):
    # YCxCz -> XYZ -> linear RGB, clamp to [0, 1] -> XYZ -> CIELAB -> Hunt adjustment
    yy = (Y + 16.0) / 116.0
    xx = Cx / 500.0 + yy
    zz = yy - Cz / 200.0
    X = xx * white[0]
    Yv = yy * white[1]
    Z = zz * white[2]
    r = min(max(xyz2rgb[0, 0] * X + xyz2rgb[0, 1] * Yv + xyz2rgb[0, 2] * Z, 0.0), 1.0)
    g = min(max(xyz2rgb[1, 0] * X + xyz2rgb[1, 1] * Yv + xyz2rgb[1, 2] * Z, 0.0), 1.0)
    b = min(max(xyz2rgb[2, 0] * X + xyz2rgb[2, 1] * Yv + xyz2rgb[2, 2] * Z, 0.0), 1.0)
    fx = _flab((rgb2xyz[0, 0] * r + rgb2xyz[0, 1] * g + rgb2xyz[0, 2] * b) / white[0])
    fy = _flab((rgb2xyz[1, 0] * r + rgb2xyz[1, 1] * g + rgb2xyz[1, 2] * b) / white[1])
    fz = _flab((rgb2xyz[2, 0] * r + rgb2xyz[2, 1] * g + rgb2xyz[2, 2] * b) / white[2])
    L = 116.0 * fy - 16.0
    a = 500.0 * (fx - fy)
    bb = 200.0 * (fy - fz)
    return L, 0.01 * L * a, 0.01 * L * bb


@kernel(parallel=True, error_model="numpy")
def _combine(fr, ft, er, et, white, xyz2rgb, rgb2xyz, cmax, out):
    # fr/ft: (3, H, W) CSF-filtered YCxCz; er/et: (4, H, W) edge x, edge y, point x, point y
    h, w = out.shape
    pccmax = PC * cmax
    for i in nb.prange(h):
        for j in range(w):
            L1, a1, b1 = _opp_to_hunt_lab(fr[0, i, j], fr[1, i, j], fr[2, i, j],
                                          white, xyz2rgb, rgb2xyz)
            L2, a2, b2 = _opp_to_hunt_lab(ft[0, i, j], ft[1, i, j], ft[2, i, j],
                                          white, xyz2rgb, rgb2xyz)
            da = a1 - a2
            db = b1 - b2
            hyab = abs(L1 - L2) + math.sqrt(da * da + db * db)
            p = hyab ** QC if hyab > 0.0 else 0.0
            if p < pccmax:
                dec = (PT / pccmax) * p
            else:
                dec = PT + ((p - pccmax) / (cmax - pccmax)) * (1.0 - PT)
            e1 = math.sqrt(er[0, i, j] ** 2 + er[1, i, j] ** 2)
            e2 = math.sqrt(et[0, i, j] ** 2 + et[1, i, j] ** 2)
            p1 = math.sqrt(er[2, i, j] ** 2 + er[3, i, j] ** 2)
            p2 = math.sqrt(et[2, i, j] ** 2 + et[3, i, j] ** 2)
            df = max(abs(e1 - e2), abs(p1 - p2))
            def_ = (df / math.sqrt(2.0)) ** QF
            out[i, j] = dec ** (1.0 - def_) if dec > 0.0 else 0.0


def _cmax() -> float:
    """HyAB^qc distance between Hunt-adjusted CIELAB green and blue."""

    def hunt(rgb):
        xyz = _RGB2XYZ @ np.asarray(rgb, float) / _WHITE
        f = np.where(xyz > 0.008856, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
        L = 116 * f[1] - 16
        return np.array([L, 0.01 * L * 500 * (f[0] - f[1]), 0.01 * L * 200 * (f[1] - f[2])])

    d = hunt([0, 1, 0]) - hunt([0, 0, 1])
    return float((abs(d[0]) + np.hypot(d[1], d[2])) ** QC)


_CMAX = _cmax()


def _filter_opponent(opp, csf):
    out = np.empty_like(opp)
    for c, ch in enumerate(("A", "RG", "BY")):
        parts = csf[ch]
        acc = None
        for wgt, k in parts:
            f = sep_filter(opp[c], k, k, mode=NEAREST) * np.float32(wgt)
            acc = f if acc is None else acc + f
        out[c] = acc
    return out


def _features(ycxcz, feat):
    gn, d1, d2 = feat
    y = ((ycxcz[0] + 16.0) / 116.0)[None]
    hx = np.concatenate([hpass(y, d1, NEAREST), hpass(y, d2, NEAREST), hpass(y, gn, NEAREST)])
    ex = vpass(hx[0:1], gn, NEAREST)
    px = vpass(hx[1:2], gn, NEAREST)
    ey = vpass(hx[2:3], d1, NEAREST)
    py = vpass(hx[2:3], d2, NEAREST)
    return np.concatenate([ex, ey, px, py])


def _ldr_from(ref, test, ppd, srgb, scale=1.0, tonemap=False):
    csf, feat = _kernels(ppd)
    h, w = ref.shape[:2]
    m = _RGB2XYZ.astype(np.float32)
    wi = (1.0 / _WHITE).astype(np.float32)
    res = []
    for img in (ref, test):
        opp = np.empty((3, h, w), np.float32)
        _to_ycxcz(img, srgb, np.float32(scale), tonemap, m, wi, opp)
        res.append((_filter_opponent(opp, csf), _features(opp, feat)))
    out = np.empty((h, w), np.float32)
    _combine(res[0][0], res[1][0], res[0][1], res[1][1], _WHITE.astype(np.float32),
             _XYZ2RGB.astype(np.float32), m, np.float32(_CMAX), out)
    return out


def flip_ldr(ref_srgb: np.ndarray, test_srgb: np.ndarray, ppd: float = DEFAULT_PPD) -> np.ndarray:
    """LDR-FLIP error map (Andersson et al. 2020).

    Parameters
    ----------
    ref_srgb, test_srgb : ndarray, shape (H, W, 3)
        sRGB-encoded images in [0, 1].
    ppd : float
        Observer pixels per degree of visual angle (> 0).

    Returns
    -------
    ndarray, float32, shape (H, W)
        Per-pixel FLIP in [0, 1]; 0 = identical.

    Raises
    ------
    ValueError
        Bad shape, non-finite values, values outside [0, 1], bad ppd.
    """
    if not (np.isfinite(ppd) and ppd > 0):
        raise InvalidInput(f"ppd must be finite and > 0, got {ppd}")
    r, t = _validate(ref_srgb, test_srgb, ldr=True)
    return _ldr_from(r, t, ppd, srgb=True)


def num_exposures(start: float, stop: float) -> int:
    """Number of HDR-FLIP exposures: ``max(2, ceil(stop - start))``."""
    return max(2, int(math.ceil(stop - start)))


def auto_exposures(ref_linear: np.ndarray, mask: np.ndarray | None = None) -> tuple[float, float]:
    """HDR-FLIP start/stop exposures from the reference (Andersson et al. 2021, sec. 3).

    ``start = log2(x_max / Y_max)``, ``stop = log2(x_max / Y_median)`` where
    ``x_max`` solves ACES(x) = 0.85 and Y is Rec.709 luminance.  Unlike
    flip-evaluator, the statistics are taken over ``mask`` (lit pixels) so
    that black backgrounds (median 0, NVlabs/flip#42) do not break it.

    Parameters
    ----------
    ref_linear : ndarray, shape (H, W, 3)
        Linear, non-negative reference.
    mask : ndarray of bool, shape (H, W), optional
        Pixels used; default all non-zero-luminance pixels.

    Returns
    -------
    (float, float)
        Start and stop exposures (stops).

    Raises
    ------
    ValueError
        If the selected pixels are all black.
    """
    y = 0.2126 * ref_linear[..., 0] + 0.7152 * ref_linear[..., 1] + 0.0722 * ref_linear[..., 2]
    sel = y[mask] if mask is not None else y[y > 0]
    if sel.size == 0 or float(np.median(sel)) <= 0:
        raise InvalidInput("HDR-FLIP: reference luminance is zero over the selected pixels")
    k0, k1, k2, k3, k4, k5 = 0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.0, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14
    t = 0.85
    c0 = (k1 - k4 * t) / (k0 - k3 * t)
    c1 = (k2 - k5 * t) / (k0 - k3 * t)
    x_max = -0.5 * c0 + math.sqrt(0.25 * c0 * c0 - c1)
    start = math.log2(x_max / float(sel.max()))
    stop = math.log2(x_max / float(np.median(sel)))
    return start, stop


def flip_hdr(
    ref_linear: np.ndarray,
    test_linear: np.ndarray,
    start_exposure: float,
    stop_exposure: float,
    n_exposures: int | None = None,
    ppd: float = DEFAULT_PPD,
) -> np.ndarray:
    """HDR-FLIP error map (Andersson et al. 2021) with explicit exposures.

    Parameters
    ----------
    ref_linear, test_linear : ndarray, shape (H, W, 3)
        Linear, non-negative RGB.
    start_exposure, stop_exposure : float
        Exposure range in stops (start <= stop).
    n_exposures : int, optional
        Number of exposures; default :func:`num_exposures`.
    ppd : float
        Pixels per degree.

    Returns
    -------
    ndarray, float32, shape (H, W)
        Per-pixel maximum of LDR-FLIP over the tone-mapped exposures.
    """
    if not (np.isfinite(start_exposure) and np.isfinite(stop_exposure)):
        raise InvalidInput("HDR-FLIP exposures must be finite")
    if stop_exposure < start_exposure:
        raise InvalidInput(f"stop exposure {stop_exposure} < start exposure {start_exposure}")
    if not (np.isfinite(ppd) and ppd > 0):
        raise InvalidInput(f"ppd must be finite and > 0, got {ppd}")
    r, t = _validate(ref_linear, test_linear, ldr=False)
    n = num_exposures(start_exposure, stop_exposure) if n_exposures is None else int(n_exposures)
    if n < 2:
        raise InvalidInput("HDR-FLIP needs at least 2 exposures")
    step = (stop_exposure - start_exposure) / (n - 1)
    out = None
    for i in range(n):
        c = start_exposure + i * step
        m = _ldr_from(r, t, ppd, srgb=False, scale=2.0**c, tonemap=True)
        out = m if out is None else np.maximum(out, m)
    return out
