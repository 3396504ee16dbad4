"""SSIM, MS-SSIM and the colour image difference CID ("C-SSIM").

* SSIM: Wang, Bovik, Sheikh, Simoncelli, "Image quality assessment: from
  error visibility to structural similarity", IEEE TIP 13(4), 2004, eq. (13)
  with K1 = 0.01, K2 = 0.03, an 11x11 Gaussian window (sigma = 1.5,
  truncate 3.5) and population (not sample) covariances; the exact
  semantics of :func:`skimage.metrics.structural_similarity` with
  ``gaussian_weights=True, sigma=1.5, use_sample_covariance=False``
  (reflect-padded filtering, mean over the map cropped by 5 pixels).
* MS-SSIM: Wang, Simoncelli, Bovik, "Multi-scale structural similarity for
  image quality assessment", Asilomar 2003, eq. (7): five scales, weights
  (0.0448, 0.2856, 0.3001, 0.2363, 0.1333), 2x2 average + decimation
  between scales.
* CID: Lissner, Preiss, Urban, Scheller Lichtenauer, Zolliker,
  "Image-difference prediction: from grayscale to color", IEEE TIP 22(2),
  2013, with the defaults of the authors' ``CID_advanced.m`` (IDFs 1-5,
  constants (0.002, 0.1, 0.1, 0.002, 0.008), 11x11 Gaussian sigma 1.5,
  'valid' windows, ``CID = 1 - prod_i mean(IDF_i)``).

All functions are pure numeric; images are float arrays of shape (H, W).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.kernel_cache import kernel

from ._filters import gaussian_kernel, reflect_index

__all__ = [
    "ssim_map",
    "ssim_index",
    "ms_ssim",
    "cid",
    "MS_SSIM_WEIGHTS",
    "CID_CONSTANTS",
    "WINDOW_SIGMA",
    "WINDOW_RADIUS",
]

WINDOW_SIGMA = 1.5
#: Half-width of the Gaussian window: int(3.5 * 1.5 + 0.5) = 5 (11x11 window).
WINDOW_RADIUS = 5
_K = gaussian_kernel(WINDOW_SIGMA, truncate=3.5)
MS_SSIM_WEIGHTS = np.array([0.0448, 0.2856, 0.3001, 0.2363, 0.1333])
CID_CONSTANTS = (0.002, 0.1, 0.1, 0.002, 0.008)


_KF = _K.astype(np.float32)


@kernel(inline="always")
def _col(j, r, w):
    # padded column j -> image column (reflect); branch-free inside the image
    jj = j - r
    return jj if (jj >= 0) & (jj < w) else reflect_index(jj, w)


@kernel(inline="always", fastmath=True)
def _hrow(buf, k, out, i):
    # out[c, i, j] = sum_t k[t] buf[c, j + t]  (taps accumulated in order, as
    # _filters._hpass; out[c, i] keeps the C layout, so the loops vectorise)
    nc, _, w = out.shape
    if k.shape[0] == 11:  # the SSIM/CID window: taps unrolled, accumulated in registers
        k0, k1, k2, k3, k4, k5, k6, k7, k8, k9, k10 = (k[0], k[1], k[2], k[3], k[4], k[5],
                                                       k[6], k[7], k[8], k[9], k[10])
        for c in range(nc):
            oc = out[c, i]
            b = buf[c]
            for j in range(w):
                oc[j] = (k0 * b[j] + k1 * b[j + 1] + k2 * b[j + 2] + k3 * b[j + 3]
                         + k4 * b[j + 4] + k5 * b[j + 5] + k6 * b[j + 6] + k7 * b[j + 7]
                         + k8 * b[j + 8] + k9 * b[j + 9] + k10 * b[j + 10])
        return
    for c in range(nc):
        oc = out[c, i]
        bc = buf[c]
        for j in range(w):
            oc[j] = 0.0
        for t in range(k.shape[0]):
            kt = k[t]
            for j in range(w):
                oc[j] += kt * bc[j + t]


@kernel(inline="always", fastmath=True)
def _vrows(src, i, k, acc):
    # acc[c, j] = sum_t k[t] src[c, reflect(i + t - r), j]  (as _filters._vpass)
    nc, h, w = src.shape
    r = (k.shape[0] - 1) // 2
    if k.shape[0] == 11:  # unrolled taps, as in _hrow
        k0, k1, k2, k3, k4, k5, k6, k7, k8, k9, k10 = (k[0], k[1], k[2], k[3], k[4], k[5],
                                                       k[6], k[7], k[8], k[9], k[10])
        i0 = reflect_index(i - 5, h)
        i1 = reflect_index(i - 4, h)
        i2 = reflect_index(i - 3, h)
        i3 = reflect_index(i - 2, h)
        i4 = reflect_index(i - 1, h)
        i6 = reflect_index(i + 1, h)
        i7 = reflect_index(i + 2, h)
        i8 = reflect_index(i + 3, h)
        i9 = reflect_index(i + 4, h)
        i10 = reflect_index(i + 5, h)
        for c in range(nc):
            a = acc[c]
            s0 = src[c, i0]
            s1 = src[c, i1]
            s2 = src[c, i2]
            s3 = src[c, i3]
            s4 = src[c, i4]
            s5 = src[c, i]
            s6 = src[c, i6]
            s7 = src[c, i7]
            s8 = src[c, i8]
            s9 = src[c, i9]
            s10 = src[c, i10]
            # three loops of <= 4 source rows: few enough pointers for LLVM's runtime
            # alias checks, so each loop vectorises (same summation order)
            for j in range(w):
                a[j] = k0 * s0[j] + k1 * s1[j] + k2 * s2[j] + k3 * s3[j]
            for j in range(w):
                a[j] = a[j] + k4 * s4[j] + k5 * s5[j] + k6 * s6[j] + k7 * s7[j]
            for j in range(w):
                a[j] = a[j] + k8 * s8[j] + k9 * s9[j] + k10 * s10[j]
        return
    for c in range(nc):
        a = acc[c]
        for j in range(w):
            a[j] = 0.0
    for t in range(k.shape[0]):
        ii = reflect_index(i + t - r, h)
        kt = k[t]
        for c in range(nc):
            a = acc[c]
            s = src[c, ii]
            for j in range(w):
                a[j] += kt * s[j]


@kernel(parallel=True, fastmath=True)
def _ssim_h(x, y, k, tmp):
    # horizontal pass of the five moment images x, y, x^2, y^2, x y (products per pixel
    # in float32, then filtered, as sep_filter(np.stack([x, y, x*x, y*y, x*y])))
    h, w = x.shape
    r = (k.shape[0] - 1) // 2
    for i in nb.prange(h):
        buf = np.empty((5, w + 2 * r), np.float32)
        for j in range(w + 2 * r):
            jj = _col(j, r, w)
            a = x[i, jj]
            b = y[i, jj]
            buf[0, j] = a
            buf[1, j] = b
            buf[2, j] = a * a
            buf[3, j] = b * b
            buf[4, j] = a * b
        _hrow(buf, k, tmp, i)


@kernel(parallel=True, error_model="numpy")
def _ssim_v(tmp, k, c1, c2, s_out, cs_out, want_cs):
    # vertical pass of the moments and the SSIM / contrast-structure maps, a row per task.
    # The parallel loop's body is one call of a row kernel compiled with the same flags:
    # numba's parfor passes, whose cost grows with the loop body, then see a few statements
    # (same arithmetic, same values; the index is cast so the row kernel has one signature).
    for i in nb.prange(tmp.shape[1]):
        _ssim_v_row(tmp, k, c1, c2, s_out, cs_out, want_cs, np.int64(i))


@kernel(error_model="numpy")
def _ssim_v_row(tmp, k, c1, c2, s_out, cs_out, want_cs, i):
    # row i of _ssim_v (no fastmath: reassociating the variances breaks SSIM(x, x) = 1)
    w = tmp.shape[2]
    acc = np.empty((5, w), np.float32)
    _vrows(tmp, i, k, acc)
    for j in range(w):
        ux = acc[0, j]
        uy = acc[1, j]
        vx = acc[2, j] - ux * ux
        vy = acc[3, j] - uy * uy
        vxy = acc[4, j] - ux * uy
        cs = (np.float32(2.0) * vxy + c2) / (vx + vy + c2)
        s_out[i, j] = ((np.float32(2.0) * ux * uy + c1) / (ux * ux + uy * uy + c1)) * cs
        if want_cs:
            cs_out[i, j] = cs


def ssim_map(x: np.ndarray, y: np.ndarray, data_range: float = 1.0, return_cs: bool = False):
    """Per-pixel SSIM map (Wang et al. 2004, eq. 13).

    Parameters
    ----------
    x, y : ndarray, shape (H, W)
        Images (reference, test).
    data_range : float
        Dynamic range L of the values; C1 = (0.01 L)^2, C2 = (0.03 L)^2.
    return_cs : bool
        Also return the contrast-structure map ``(2 s_xy + C2)/(s_x^2 + s_y^2 + C2)``.

    Returns
    -------
    ssim : ndarray, float32, shape (H, W)
        Full-size map (border pixels use reflected windows).
    cs : ndarray, float32, shape (H, W)
        Only with ``return_cs``.
    """
    if x.shape != y.shape or x.ndim != 2:
        raise InvalidInput(f"ssim_map needs two equal (H, W) arrays, got {x.shape} and {y.shape}")
    c1 = np.float32((0.01 * data_range) ** 2)
    c2 = np.float32((0.03 * data_range) ** 2)
    x = np.ascontiguousarray(x, np.float32)
    y = np.ascontiguousarray(y, np.float32)
    h, w = x.shape
    tmp = np.empty((5, h, w), np.float32)
    _ssim_h(x, y, _KF, tmp)
    s = np.empty((h, w), np.float32)
    cs = np.empty((h, w) if return_cs else (1, 1), np.float32)
    _ssim_v(tmp, _KF, c1, c2, s, cs, return_cs)
    return (s, cs) if return_cs else s


@kernel(nogil=True)  # nogil: service worker threads overlap here
def _masked_sum(m, sel, pad):
    h, w = m.shape
    s = 0.0
    n = 0
    for i in range(pad, h - pad):
        rs = 0.0
        for j in range(pad, w - pad):
            if sel.size == 0 or sel[i, j]:
                rs += m[i, j]
                n += 1
        s += rs
    return s, n


def _crop_mean(m: np.ndarray, mask: np.ndarray | None, pad: int = WINDOW_RADIUS) -> float:
    h, w = m.shape
    if h <= 2 * pad or w <= 2 * pad:
        return float(m[pad : h - pad, pad : w - pad].mean(dtype=np.float64))
    sel = np.zeros((0, 0), np.bool_) if mask is None else np.ascontiguousarray(mask, np.bool_)
    s, n = _masked_sum(np.ascontiguousarray(m), sel, pad)
    if n == 0:
        raise InvalidInput("region 'lit': no masked pixels inside the SSIM window border")
    return float(s / n)


def ssim_index(
    x: np.ndarray, y: np.ndarray, data_range: float = 1.0, mask: np.ndarray | None = None
) -> float:
    """Mean SSIM, identical to ``skimage.metrics.structural_similarity``.

    Parameters
    ----------
    x, y : ndarray, shape (H, W) or (H, W, C)
        Images; for C channels the per-channel mean SSIMs are averaged
        (skimage ``channel_axis=-1``).
    data_range : float
        Dynamic range of the values.
    mask : ndarray of bool, shape (H, W), optional
        If given, the map is averaged over masked pixels only (after the
        5-pixel border crop).

    Returns
    -------
    float
        Mean SSIM in [-1, 1]; 1 for identical images.
    """
    if x.ndim == 3:
        return float(
            np.mean([ssim_index(x[..., c], y[..., c], data_range, mask) for c in range(x.shape[2])])
        )
    if min(x.shape) < 2 * WINDOW_RADIUS + 1:
        raise InvalidInput(f"SSIM needs images of at least 11x11 pixels, got {x.shape}")
    return _crop_mean(ssim_map(x, y, data_range), mask)


def _downsample(img: np.ndarray) -> np.ndarray:
    """2x2 box filter ('symmetric' padding) followed by decimation by 2 (Wang 2003)."""
    h, w = img.shape
    p = np.pad(img, ((0, h % 2), (0, w % 2)), mode="symmetric")
    return 0.25 * (p[0::2, 0::2] + p[1::2, 0::2] + p[0::2, 1::2] + p[1::2, 1::2])


def ms_ssim(
    x: np.ndarray, y: np.ndarray, data_range: float = 1.0, mask: np.ndarray | None = None
) -> float:
    """Multi-scale SSIM (Wang et al. 2003, eq. 7).

    ``MS-SSIM = l_M^{w_M} prod_{j=1..M} cs_j^{w_j}`` with M = 5; the
    per-scale means are clipped at 0 before the fractional powers (negative
    structure correlation counts as no similarity).

    Parameters
    ----------
    x, y : ndarray, shape (H, W)
        Images; both sides must be >= 176 pixels (11 * 2^4).
    data_range : float
        Dynamic range.
    mask : ndarray of bool, shape (H, W), optional
        Region; downsampled with the same 2x2 average (a pixel stays in the
        region when >= half of its 2x2 parents are in it).

    Returns
    -------
    float
        MS-SSIM in [0, 1]; 1 for identical images.
    """
    n = len(MS_SSIM_WEIGHTS)
    if min(x.shape) < (2 * WINDOW_RADIUS + 1) * 2 ** (n - 1):
        raise InvalidInput(f"MS-SSIM needs images of at least 176x176 pixels, got {x.shape}")
    x = np.asarray(x, np.float32)
    y = np.asarray(y, np.float32)
    m = None if mask is None else mask.astype(np.float32)
    vals = []
    for j in range(n):
        s, cs = ssim_map(x, y, data_range, return_cs=True)
        mb = None if m is None else m >= 0.5
        vals.append(_crop_mean(s if j == n - 1 else cs, mb))
        if j < n - 1:
            x, y = _downsample(x), _downsample(y)
            if m is not None:
                m = _downsample(m)
    v = np.clip(np.array(vals), 0.0, None)
    return float(np.prod(v**MS_SSIM_WEIGHTS))


def cid(
    lab1: np.ndarray, lab2: np.ndarray, mask: np.ndarray | None = None, return_maps: bool = False
):
    """Colour image difference CID of Lissner et al. (2013), "C-SSIM".

    Working colour space: CIELAB (D65) instead of LAB2000HL (whose lookup
    tables are not available), and no S-CIELAB pre-filtering (image
    appearance model off); everything else follows the authors'
    ``CID_advanced.m`` defaults: with Gaussian-window statistics
    (11x11, sigma 1.5, 'valid') of lightness L, chroma C = sqrt(a^2 + b^2) and
    the local mean of the pixel-wise hue difference
    ΔH = sqrt(max(Δa^2 + Δb^2 - ΔC^2, 0)),

    1. lightness       l_L = 1 / (c1 ΔμL^2 + 1)
    2. lightness contr. c_L = (c2 + 2 σL1 σL2) / (c2 + σL1^2 + σL2^2)
    3. lightness struct. s_L = (c3 + σL12) / (c3 + σL1 σL2)
    4. chroma          l_C = 1 / (c4 ΔμC^2 + 1)
    5. hue             l_H = 1 / (c5 μ(ΔH)^2 + 1)

    with (c1..c5) = (0.002, 0.1, 0.1, 0.002, 0.008), and
    ``CID = 1 - prod_i mean(IDF_i)`` (each map averaged first, "MAP" order).

    Parameters
    ----------
    lab1, lab2 : ndarray, shape (H, W, 3)
        CIELAB images (L in [0, 100]).
    mask : ndarray of bool, shape (H, W), optional
        Average the maps over masked window centres only.
    return_maps : bool
        Also return the per-pixel map ``1 - prod_i IDF_i`` of shape (H, W)
        (zero on the 5-pixel border, where windows are not 'valid').

    Returns
    -------
    float
        CID in [0, 1]; 0 for identical images, larger = more different.
    ndarray, float32, shape (H, W)
        Only with ``return_maps``.
    """
    if lab1.shape != lab2.shape or lab1.ndim != 3:
        raise InvalidInput(f"cid needs two equal (H, W, 3) arrays, got {lab1.shape}, {lab2.shape}")
    if min(lab1.shape[:2]) < 2 * WINDOW_RADIUS + 1:
        raise InvalidInput(f"CID needs images of at least 11x11 pixels, got {lab1.shape[:2]}")
    h, w = lab1.shape[:2]
    r = WINDOW_RADIUS
    tmp = np.empty((8, h, w), np.float32)
    _cid_h(np.ascontiguousarray(lab1, np.float32), np.ascontiguousarray(lab2, np.float32),
           _KF, tmp)
    if mask is None:
        sel = np.ones((h, w), np.bool_)
    else:
        sel = np.ascontiguousarray(mask, np.bool_)
    sel_valid = np.zeros((h, w), np.bool_)
    sel_valid[r : h - r, r : w - r] = sel[r : h - r, r : w - r]
    if not sel_valid.any():
        raise InvalidInput("region 'lit': no masked pixels inside the CID window border")
    full = np.zeros((h, w), np.float32)
    # the per-row sums, added in row order (as numba's sum(axis=0), which cost seconds to
    # compile inside the kernel)
    sums = _cid_v(tmp, _KF, sel_valid, full).sum(axis=0)
    prod = float(np.prod(sums / np.count_nonzero(sel_valid)))
    # clip float rounding (identical images give exactly 0)
    value = min(max(1.0 - prod, 0.0), 1.0)
    return (value, full) if return_maps else value


@kernel(inline="always", fastmath=True)
def _cid_px(lab1, lab2, i, jj, buf, j):
    L1 = lab1[i, jj, 0]
    a1 = lab1[i, jj, 1]
    b1 = lab1[i, jj, 2]
    L2 = lab2[i, jj, 0]
    a2 = lab2[i, jj, 1]
    b2 = lab2[i, jj, 2]
    c1 = np.sqrt(a1 * a1 + b1 * b1)
    c2 = np.sqrt(a2 * a2 + b2 * b2)
    da = a1 - a2
    db = b1 - b2
    dc = c1 - c2
    buf[0, j] = L1
    buf[1, j] = L2
    buf[2, j] = L1 * L1
    buf[3, j] = L2 * L2
    buf[4, j] = L1 * L2
    buf[5, j] = c1
    buf[6, j] = c2
    buf[7, j] = np.sqrt(max(da * da + db * db - dc * dc, np.float32(0.0)))


@kernel(parallel=True, fastmath=True)
def _cid_h(lab1, lab2, k, tmp):
    # per pixel L1, L2, L1^2, L2^2, L1 L2, C1, C2, ΔH (float32), horizontal pass
    for i in nb.prange(lab1.shape[0]):
        _cid_h_row(lab1, lab2, k, tmp, np.int64(i))  # one call per row: see _ssim_v


@kernel(fastmath=True)
def _cid_h_row(lab1, lab2, k, tmp, i):
    # row i of _cid_h
    w = lab1.shape[1]
    r = (k.shape[0] - 1) // 2
    buf = np.empty((8, w + 2 * r), np.float32)
    for j in range(r, w + r):  # interior columns (vectorised)
        _cid_px(lab1, lab2, i, j - r, buf, j)
    for j in range(r):  # reflected borders
        _cid_px(lab1, lab2, i, reflect_index(j - r, w), buf, j)
        _cid_px(lab1, lab2, i, reflect_index(w + j, w), buf, w + r + j)
    _hrow(buf, k, tmp, i)


_C0, _C1, _C2, _C3, _C4 = CID_CONSTANTS


@kernel(parallel=True, fastmath=True, error_model="numpy")
def _cid_v(tmp, k, sel, full):
    # vertical pass, the five IDF maps (float64) at the selected window centres, their
    # per-row sums (returned, shape (h, 5)) and the map 1 - prod IDF_i (0 outside sel);
    # fastmath lets the row sums vectorise (float64: the variance cancellation stays
    # harmless, CID(x, x) ~ 1e-15)
    h = tmp.shape[1]
    rows = np.zeros((h, 5), np.float64)
    for i in nb.prange(h):
        _cid_v_row(tmp, k, sel, full, rows, np.int64(i))  # one call: see _ssim_v
    return rows


@kernel(fastmath=True, error_model="numpy")
def _cid_v_row(tmp, k, sel, full, rows, i):
    # row i of _cid_v
    w = tmp.shape[2]
    acc = np.empty((8, w), np.float32)
    _vrows(tmp, i, k, acc)
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    s4 = 0.0
    for j in range(w):
        mL1 = np.float64(acc[0, j])
        mL2 = np.float64(acc[1, j])
        vL1 = max(acc[2, j] - mL1 * mL1, 0.0)
        vL2 = max(acc[3, j] - mL2 * mL2, 0.0)
        cL12 = acc[4, j] - mL1 * mL2
        sL1 = np.sqrt(vL1)
        sL2 = np.sqrt(vL2)
        dL = mL1 - mL2
        dC = np.float64(acc[5, j]) - acc[6, j]
        mdH = np.float64(acc[7, j])
        m0 = 1.0 / (_C0 * dL * dL + 1.0)
        m1 = (_C1 + 2.0 * sL1 * sL2) / (_C1 + vL1 + vL2)
        m2 = (_C2 + cL12) / (_C2 + sL1 * sL2)
        m3 = 1.0 / (_C3 * dC * dC + 1.0)
        m4 = 1.0 / (_C4 * mdH * mdH + 1.0)
        on = sel[i, j]
        s0 += m0 if on else 0.0
        s1 += m1 if on else 0.0
        s2 += m2 if on else 0.0
        s3 += m3 if on else 0.0
        s4 += m4 if on else 0.0
        full[i, j] = np.float32(1.0 - m0 * m1 * m2 * m3 * m4) if on else np.float32(0.0)
    rows[i, 0] = s0
    rows[i, 1] = s1
    rows[i, 2] = s2
    rows[i, 3] = s3
    rows[i, 4] = s4
