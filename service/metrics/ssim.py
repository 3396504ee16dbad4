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

from ._filters import REFLECT, gaussian_kernel, sep_filter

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


def _moments(x: np.ndarray, y: np.ndarray):
    """Gaussian-weighted local means, variances and covariance (population)."""
    x = np.asarray(x, np.float32)
    y = np.asarray(y, np.float32)
    f = sep_filter(np.stack([x, y, x * x, y * y, x * y]), _K, mode=REFLECT)
    ux, uy, uxx, uyy, uxy = f
    return ux, uy, uxx - ux * ux, uyy - uy * uy, uxy - ux * uy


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
        raise ValueError(f"ssim_map needs two equal (H, W) arrays, got {x.shape} and {y.shape}")
    c1 = np.float32((0.01 * data_range) ** 2)
    c2 = np.float32((0.03 * data_range) ** 2)
    ux, uy, vx, vy, vxy = _moments(x, y)
    cs = (2 * vxy + c2) / (vx + vy + c2)
    s = ((2 * ux * uy + c1) / (ux * ux + uy * uy + c1)) * cs
    return (s, cs) if return_cs else s


def _crop_mean(m: np.ndarray, mask: np.ndarray | None, pad: int = WINDOW_RADIUS) -> float:
    h, w = m.shape
    inner = m[pad : h - pad, pad : w - pad]
    if mask is None:
        return float(inner.mean(dtype=np.float64))
    sel = mask[pad : h - pad, pad : w - pad]
    if not sel.any():
        raise ValueError("region 'lit': no masked pixels inside the SSIM window border")
    return float(inner[sel].mean(dtype=np.float64))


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
        raise ValueError(f"SSIM needs images of at least 11x11 pixels, got {x.shape}")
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
        raise ValueError(f"MS-SSIM needs images of at least 176x176 pixels, got {x.shape}")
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
        raise ValueError(f"cid needs two equal (H, W, 3) arrays, got {lab1.shape}, {lab2.shape}")
    if min(lab1.shape[:2]) < 2 * WINDOW_RADIUS + 1:
        raise ValueError(f"CID needs images of at least 11x11 pixels, got {lab1.shape[:2]}")
    h, w = lab1.shape[:2]
    r = WINDOW_RADIUS
    stack = np.empty((8, h, w), np.float32)
    _cid_prep(np.ascontiguousarray(lab1, np.float32), np.ascontiguousarray(lab2, np.float32), stack)
    f = sep_filter(stack, _K, mode=REFLECT)
    if mask is None:
        sel = np.ones((h, w), np.bool_)
    else:
        sel = np.ascontiguousarray(mask, np.bool_)
    sel_valid = np.zeros((h, w), np.bool_)
    sel_valid[r : h - r, r : w - r] = sel[r : h - r, r : w - r]
    if not sel_valid.any():
        raise ValueError("region 'lit': no masked pixels inside the CID window border")
    full = np.zeros((h, w), np.float32)
    sums = _cid_maps(f, sel_valid, np.array(CID_CONSTANTS, np.float64), full)
    prod = float(np.prod(sums / np.count_nonzero(sel_valid)))
    # clip float rounding (identical images give exactly 0)
    value = min(max(1.0 - prod, 0.0), 1.0)
    return (value, full) if return_maps else value


@nb.njit(parallel=True, cache=True)
def _cid_prep(lab1, lab2, out):
    h, w = lab1.shape[:2]
    for i in nb.prange(h):
        for j in range(w):
            L1 = lab1[i, j, 0]
            a1 = lab1[i, j, 1]
            b1 = lab1[i, j, 2]
            L2 = lab2[i, j, 0]
            a2 = lab2[i, j, 1]
            b2 = lab2[i, j, 2]
            c1 = np.sqrt(a1 * a1 + b1 * b1)
            c2 = np.sqrt(a2 * a2 + b2 * b2)
            da = a1 - a2
            db = b1 - b2
            dc = c1 - c2
            out[0, i, j] = L1
            out[1, i, j] = L2
            out[2, i, j] = L1 * L1
            out[3, i, j] = L2 * L2
            out[4, i, j] = L1 * L2
            out[5, i, j] = c1
            out[6, i, j] = c2
            out[7, i, j] = np.sqrt(max(da * da + db * db - dc * dc, np.float32(0.0)))


@nb.njit(parallel=True, cache=True)
def _cid_maps(f, sel, c, full):
    h, w = sel.shape
    rows = np.zeros((h, 5), np.float64)
    for i in nb.prange(h):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        s4 = 0.0
        for j in range(w):
            if not sel[i, j]:
                continue
            mL1 = np.float64(f[0, i, j])
            mL2 = np.float64(f[1, i, j])
            vL1 = max(f[2, i, j] - mL1 * mL1, 0.0)
            vL2 = max(f[3, i, j] - mL2 * mL2, 0.0)
            cL12 = f[4, i, j] - mL1 * mL2
            sL1 = np.sqrt(vL1)
            sL2 = np.sqrt(vL2)
            dL = mL1 - mL2
            dC = np.float64(f[5, i, j]) - f[6, i, j]
            mdH = np.float64(f[7, i, j])
            m0 = 1.0 / (c[0] * dL * dL + 1.0)
            m1 = (c[1] + 2.0 * sL1 * sL2) / (c[1] + vL1 + vL2)
            m2 = (c[2] + cL12) / (c[2] + sL1 * sL2)
            m3 = 1.0 / (c[3] * dC * dC + 1.0)
            m4 = 1.0 / (c[4] * mdH * mdH + 1.0)
            s0 += m0
            s1 += m1
            s2 += m2
            s3 += m3
            s4 += m4
            full[i, j] = 1.0 - m0 * m1 * m2 * m3 * m4
        rows[i, 0] = s0
        rows[i, 1] = s1
        rows[i, 2] = s2
        rows[i, 3] = s3
        rows[i, 4] = s4
    return rows.sum(axis=0)
