"""Colour conversions and colour-difference formulas (pure numeric).

Pinned pipeline for all CIELAB-based metrics (ΔE76, ΔE2000, C-SSIM):

1. sRGB-encoded display values in [0, 1] -> linear RGB with the inverse
   sRGB transfer function (IEC 61966-2-1:1999).
2. Linear sRGB -> CIE XYZ with the IEC 61966-2-1 matrix (D65)::

       [[0.4124, 0.3576, 0.1805],
        [0.2126, 0.7152, 0.0722],
        [0.0193, 0.1192, 0.9505]]

   scaled so display white has Y = 1.
3. XYZ -> CIELAB (CIE 15:2004, eq. 8.1-8.3) relative to the D65 white
   ``(Xn, Yn, Zn) = (0.9505, 1.0, 1.0890)`` (the row sums of that matrix, so
   RGB white maps exactly to L* = 100, a* = b* = 0).

CIEDE2000 follows Sharma, Wu, Dalal, "The CIEDE2000 color-difference
formula: implementation notes, supplementary test data, and mathematical
observations", Color Res. Appl. 30(1), 2005, eqs. (1)-(17), with
kL = kC = kH = 1.

ΔE_ITP follows ITU-R BT.2124-0 (2019) through colour-science
(``colour.RGB_to_ICtCp`` with ``method="ITU-R BT.2100-2 PQ"`` and
``colour.difference.delta_E_ITP``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from brdfdiff.display import REC709_LUMA, _clip01, _srgb_enc1, srgb_decode
from brdfdiff.errors import InvalidInput
from brdfdiff.infra.fastmath import atan2_vec as _atan2
from brdfdiff.infra.kernel_cache import kernel
from brdfdiff.lut import cbrt_unit, srgb_decode_unit

__all__ = [
    "M_SRGB_TO_XYZ",
    "WHITE_D65",
    "srgb_to_lab",
    "delta_e76_map",
    "delta_e2000_map",
    "delta_e2000_pairs",
    "delta_e_itp_map",
    "DISPLAY_WHITE_CD_M2",
]

#: IEC 61966-2-1 linear sRGB -> XYZ (D65) matrix.
M_SRGB_TO_XYZ = np.array(
    [[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]],
    dtype=np.float64,
)
#: D65 reference white used for CIELAB (row sums of :data:`M_SRGB_TO_XYZ`).
WHITE_D65 = M_SRGB_TO_XYZ.sum(axis=1)

#: Absolute luminance of display white (cd/m^2) assumed for ΔE_ITP.
DISPLAY_WHITE_CD_M2 = 100.0

_EPS_LAB = (6.0 / 29.0) ** 3
_KAPPA_LAB = 1.0 / (3.0 * (6.0 / 29.0) ** 2)
_M32 = M_SRGB_TO_XYZ.astype(np.float32)
_INV_WHITE32 = (1.0 / WHITE_D65).astype(np.float32)
# matrix rows pre-divided by the white point (float32 constants of the kernels)
_MW = [[float(np.float32(_M32[i, j]) * np.float32(_INV_WHITE32[i])) for j in range(3)]
       for i in range(3)]
_MX0, _MX1, _MX2 = _MW[0]
_MY0, _MY1, _MY2 = _MW[1]
_MZ0, _MZ1, _MZ2 = _MW[2]
_W_R, _W_G, _W_B = (float(v) for v in REC709_LUMA)


@kernel(inline="always", fastmath=True, error_model="numpy")
def _flab(t):
    # CIE 15:2004 eq. 8.3: f(t) = t^(1/3) if t > (6/29)^3 else t/(3 (6/29)^2) + 4/29
    x = cbrt_unit(t)
    lin = t * np.float32(_KAPPA_LAB) + np.float32(4.0 / 29.0)
    return x if t > np.float32(_EPS_LAB) else lin


@kernel(inline="always", fastmath=True, error_model="numpy")
def _lab_px(r, g, b):
    # sRGB-encoded (r, g, b) -> (L*, a*, b*); shared by every CIELAB kernel so that
    # the fused display pass and srgb_to_lab give identical values
    r = srgb_decode_unit(r)
    g = srgb_decode_unit(g)
    b = srgb_decode_unit(b)
    fx = _flab(np.float32(_MX0) * r + np.float32(_MX1) * g + np.float32(_MX2) * b)
    fy = _flab(np.float32(_MY0) * r + np.float32(_MY1) * g + np.float32(_MY2) * b)
    fz = _flab(np.float32(_MZ0) * r + np.float32(_MZ1) * g + np.float32(_MZ2) * b)
    return (np.float32(116.0) * fy - np.float32(16.0), np.float32(500.0) * (fx - fy),
            np.float32(200.0) * (fy - fz))


_CHUNK = 1024


@kernel(parallel=True, fastmath=True, error_model="numpy")
def _srgb_to_lab(rgb, out):
    # flat arrays, pixel p at 3p .. 3p + 2; per chunk: de-interleave, convert planar
    # (table gathers vectorise there, not on stride-3 data), interleave
    n = rgb.shape[0] // 3
    nchunk = (n + _CHUNK - 1) // _CHUNK
    for c in nb.prange(nchunk):
        lo = c * _CHUNK
        m = min(_CHUNK, n - lo)
        r = np.empty(_CHUNK, np.float32)
        g = np.empty(_CHUNK, np.float32)
        b = np.empty(_CHUNK, np.float32)
        for k in range(m):
            q = 3 * (lo + k)
            r[k] = rgb[q]
            g[k] = rgb[q + 1]
            b[k] = rgb[q + 2]
        for k in range(m):
            r[k], g[k], b[k] = _lab_px(r[k], g[k], b[k])
        for k in range(m):
            q = 3 * (lo + k)
            out[q] = r[k]
            out[q + 1] = g[k]
            out[q + 2] = b[k]


@kernel(parallel=True, fastmath=True, error_model="numpy")
def _display_lab(img, s, srgb, luma, lab):
    # one pass: srgb = encode(clip(s img)), luma = Rec.709 weights . srgb, lab = CIELAB(srgb)
    # (flat arrays, pixel p at 3p .. 3p + 2; chunked as in _srgb_to_lab)
    # (kept as one parallel loop, unlike _de2000_flat: split into a per-chunk call, its
    # fastmath luma values changed in the last bit)
    n = luma.shape[0]
    nchunk = (n + _CHUNK - 1) // _CHUNK
    for c in nb.prange(nchunk):
        lo = c * _CHUNK
        m = min(_CHUNK, n - lo)
        r = np.empty(_CHUNK, np.float32)
        g = np.empty(_CHUNK, np.float32)
        b = np.empty(_CHUNK, np.float32)
        for k in range(m):
            q = 3 * (lo + k)
            r[k] = _clip01(img[q] * s)
            g[k] = _clip01(img[q + 1] * s)
            b[k] = _clip01(img[q + 2] * s)
        for k in range(m):
            r[k] = _srgb_enc1(r[k])
            g[k] = _srgb_enc1(g[k])
            b[k] = _srgb_enc1(b[k])
        for k in range(m):
            q = 3 * (lo + k)
            srgb[q] = r[k]
            srgb[q + 1] = g[k]
            srgb[q + 2] = b[k]
            luma[lo + k] = np.float32(_W_R) * r[k] + np.float32(_W_G) * g[k] + \
                np.float32(_W_B) * b[k]
        for k in range(m):
            r[k], g[k], b[k] = _lab_px(r[k], g[k], b[k])
        for k in range(m):
            q = 3 * (lo + k)
            lab[q] = r[k]
            lab[q + 1] = g[k]
            lab[q + 2] = b[k]


def display_lab(linear: np.ndarray, s: float):
    """Display image, its luma and its CIELAB in one pass.

    Parameters
    ----------
    linear : ndarray, float32, shape (H, W, 3)
        Linear render.
    s : float
        Exposure scale (:func:`brdfdiff.display.exposure_scale`).

    Returns
    -------
    srgb : ndarray, float32, (H, W, 3)
        Equal to :func:`brdfdiff.display.to_display`'s image for the same scale.
    luma : ndarray, float32, (H, W)
        ``brdfdiff.display.luma(srgb)`` (to float32 rounding).
    lab : ndarray, float32, (H, W, 3)
        Equal to ``srgb_to_lab(srgb)``.
    """
    a = np.ascontiguousarray(linear, dtype=np.float32)
    h, w = a.shape[:2]
    srgb = np.empty((h, w, 3), np.float32)
    luma = np.empty((h, w), np.float32)
    lab = np.empty((h, w, 3), np.float32)
    # the input as it comes (not a read-only view, which would let one specialisation serve
    # the cached reference and the test, 3 s less compile time): with read-only input the
    # service's loaded throughput fell from 40-42 to 34-38 req/s (bench/bench_load.py)
    _display_lab(a.reshape(-1), np.float32(s), srgb.reshape(-1), luma.reshape(-1),
                 lab.reshape(-1))
    return srgb, luma, lab


def srgb_to_lab(display: np.ndarray) -> np.ndarray:
    """Convert sRGB display values to CIELAB (D65), see module docstring.

    Parameters
    ----------
    display : ndarray, shape (..., 3)
        sRGB-encoded values, clipped to [0, 1].

    Returns
    -------
    ndarray, float32, shape (..., 3)
        L* in [0, 100], a*, b* (absolute error < 1e-4 against float64).
    """
    a = np.ascontiguousarray(display, dtype=np.float32)
    flat = a.reshape(-1, 3)
    out = np.empty(flat.shape, np.float32)
    _srgb_to_lab(flat.reshape(-1), out.reshape(-1))
    return out.reshape(a.shape)


def delta_e76_map(lab1: np.ndarray, lab2: np.ndarray) -> np.ndarray:
    """CIE 1976 colour difference ``sqrt(ΔL*^2 + Δa*^2 + Δb*^2)`` (CIE 15:2004 eq. 8.4).

    Parameters
    ----------
    lab1, lab2 : ndarray, shape (..., 3)
        CIELAB values.

    Returns
    -------
    ndarray, float32, shape (...)
    """
    d = np.asarray(lab1, np.float32) - np.asarray(lab2, np.float32)
    return np.sqrt(np.einsum("...i,...i->...", d, d))


_DEG = np.pi / 180.0
_C30, _S30 = float(np.cos(30 * _DEG)), float(np.sin(30 * _DEG))
_C6, _S6 = float(np.cos(6 * _DEG)), float(np.sin(6 * _DEG))
_C63, _S63 = float(np.cos(63 * _DEG)), float(np.sin(63 * _DEG))



@kernel(inline="always", error_model="numpy")
def _hue_t(wx, wy):
    """cos/sin of the mean hue h̄' from the direction (wx, wy), and T of Sharma et al. (2005),
    eq. (15), from multiple-angle identities (no trigonometric calls)."""
    wn = math.sqrt(wx * wx + wy * wy)
    ch = wx / wn
    sh = wy / wn
    c2h = 2.0 * ch * ch - 1.0
    s2h = 2.0 * sh * ch
    c3h = ch * (4.0 * ch * ch - 3.0)
    s3h = sh * (3.0 - 4.0 * sh * sh)
    c4h = 2.0 * c2h * c2h - 1.0
    s4h = 2.0 * s2h * c2h
    t = (  # eq. (15)
        1.0
        - 0.17 * (ch * _C30 + sh * _S30)
        + 0.24 * c2h
        + 0.32 * (c3h * _C6 - s3h * _S6)
        - 0.20 * (c4h * _C63 + s4h * _S63)
    )
    return ch, sh, t


@kernel(inline="always", error_model="numpy")
def _exp_neg(x):
    """exp(x) for x <= 0 (x clamped at -25.6, where exp < 8e-12), branch-free.

    exp(x) = exp(x / 32)^32: Taylor polynomial of degree 16 on [-0.8, 0]
    (truncation < 1e-16), five squarings (relative error < 1e-14).
    """
    y = max(x, -25.6) * (1.0 / 32.0)
    p = 1.0 / 20922789888000.0  # 1/16!
    for k in range(15, 0, -1):
        p = p * y + _INV_FACT[k]
    p = p * y + 1.0
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p * p


_INV_FACT = tuple(1.0 / math.factorial(k) for k in range(16))


@kernel(inline="always", error_model="numpy")
def _sin_small(z):
    # sin(z) for |z| <= pi/3: odd Taylor polynomial to degree 19 (error < 1e-17)
    z2 = z * z
    p = -1.0 / 121645100408832000.0  # -1/19!
    p = p * z2 + 1.0 / 355687428096000.0
    p = p * z2 - 1.0 / 1307674368000.0
    p = p * z2 + 1.0 / 6227020800.0
    p = p * z2 - 1.0 / 39916800.0
    p = p * z2 + 1.0 / 362880.0
    p = p * z2 - 1.0 / 5040.0
    p = p * z2 + 1.0 / 120.0
    p = p * z2 - 1.0 / 6.0
    return z + z * z2 * p


@kernel(inline="always", error_model="numpy")
def _de2000_vec(L1, a1, b1, L2, a2, b2):
    """CIEDE2000 of one pair, Sharma, Wu, Dalal (2005) eqs. (1)-(22), kL=kC=kH=1, branch-free
    (vectorisable).

    The hue terms are evaluated with exact trigonometric identities instead
    of the hue angles themselves: with u_i = (a'_i, b_i),
    ΔH' = 2 sqrt(C'1 C'2) sin(Δh'/2) = sign(u1 x u2) sqrt(C'1 C'2) |u1/C'1 - u2/C'2|
    (eqs. 10-11), the mean hue h̄' of eq. (14) is the direction of the
    short-arc bisector u1/C'1 + u2/C'2 (or of the non-zero vector when one
    chroma is 0), and cos(k h̄' + φ) in eq. (15) follows from cos h̄', sin h̄'
    by multiple-angle formulas.  Only eq. (16) needs h̄' in degrees (atan2).

    Divisions by zero chroma are replaced by multiplications with 0 (the unit
    hue vector of a zero-chroma colour is (0, 0), which gives exactly the
    special cases of eqs. (10)-(14)).  At exactly opposite hues
    (|h'1 - h'2| = 180 deg, where CIEDE2000 itself is discontinuous, Sharma et
    al. 2005 sec. 3) the (measure-zero) tie is resolved with
    h̄' = (h'1 + h'2) / 2 in closed form: the hue of the colour in [0, 180) deg
    plus 90 deg, and ΔH' >= 0.  Eq. (16): for h̄' in [0, 150] deg,
    |h̄' - 275| >= 125 deg, exp(-25) < 1.4e-11, so R_T < 3e-11 and is set to 0;
    elsewhere it uses the polynomial atan2/exp/sin (relative error < 1e-10).
    """
    p25_7 = 6103515625.0  # 25^7
    c1 = math.sqrt(a1 * a1 + b1 * b1)  # eq. (2)
    c2 = math.sqrt(a2 * a2 + b2 * b2)
    cbar = 0.5 * (c1 + c2)
    cb2 = cbar * cbar
    cb7 = cb2 * cb2 * cb2 * cbar
    g1 = 1.5 - 0.5 * math.sqrt(cb7 / (cb7 + p25_7))  # 1 + G, eq. (3)
    a1p = g1 * a1  # eq. (4)
    a2p = g1 * a2
    c1p = math.sqrt(a1p * a1p + b1 * b1)  # eq. (5)
    c2p = math.sqrt(a2p * a2p + b2 * b2)
    i1 = 1.0 / c1p if c1p > 0.0 else 0.0
    i2 = 1.0 / c2p if c2p > 0.0 else 0.0
    u1x = a1p * i1
    u1y = b1 * i1
    u2x = a2p * i2
    u2y = b2 * i2
    # eqs. (10)-(11): |u1/C'1 - u2/C'2| = 2 |sin(Δh'/2)|, 0 when a chroma is 0
    ux = u1x - u2x
    uy = u1y - u2y
    dHp = math.sqrt(c1p * c2p * (ux * ux + uy * uy))
    cross = a1p * b2 - b1 * a2p
    dHp = -dHp if cross < 0.0 else dHp
    # eq. (14): mean hue direction
    wx = u1x + u2x
    wy = u1y + u2y
    tie = wx * wx + wy * wy < 1e-24  # opposite hues, or both chromas 0
    up1 = (u1y > 0.0) | ((u1y == 0.0) & (u1x > 0.0))  # h'1 in [0, 180) deg
    vx = u1x if up1 else u2x
    vy = u1y if up1 else u2y
    zero = (c1p == 0.0) & (c2p == 0.0)
    wx = (1.0 if zero else -vy) if tie else wx
    wy = (0.0 if zero else vx) if tie else wy
    ch, sh, t = _hue_t(wx, wy)
    # eq. (16), zero for h̄' in [0, 150] deg (see the docstring)
    hbar = _atan2(sh, ch)
    hbar = hbar + 2.0 * math.pi if hbar < 0.0 else hbar
    hd = (hbar * (1.0 / _DEG) - 275.0) * (1.0 / 25.0)
    skip = (sh >= 0.0) & (ch >= -0.8660254037844386)
    dtheta = 0.0 if skip else (30.0 * _DEG) * _exp_neg(-hd * hd)  # radians
    Lbar = 0.5 * (L1 + L2)  # eq. (12)
    Cbp = 0.5 * (c1p + c2p)  # eq. (13)
    cp2 = Cbp * Cbp
    cp7 = cp2 * cp2 * cp2 * Cbp
    rc = 2.0 * math.sqrt(cp7 / (cp7 + p25_7))  # eq. (17)
    l50 = (Lbar - 50.0) * (Lbar - 50.0)
    sl = 1.0 + 0.015 * l50 / math.sqrt(20.0 + l50)  # eq. (18)
    sc = 1.0 + 0.045 * Cbp  # eq. (19)
    shh = 1.0 + 0.015 * Cbp * t  # eq. (20)
    rt = -_sin_small(2.0 * dtheta) * rc  # eq. (21)
    xl = (L2 - L1) / sl  # eq. (8)
    xc = (c2p - c1p) / sc  # eq. (9)
    xh = dHp / shh
    return math.sqrt(max(xl * xl + xc * xc + xh * xh + rt * xc * xh, 0.0))  # eq. (22)


@kernel(parallel=True, error_model="numpy")
def _de2000_flat(lab1, lab2, out):
    # flat (3n,) inputs, out (n,).  One kernel, not a prange over a row kernel: split, LLVM
    # must assume that out may alias the inputs and the loop runs 2.5x slower (measured,
    # bench/bench_metrics.py), for 1.4 s less compile time.
    n = out.shape[0]
    nchunk = (n + 4095) // 4096
    for c in nb.prange(nchunk):
        for p in range(c * 4096, min(c * 4096 + 4096, n)):
            q = 3 * p
            out[p] = _de2000_vec(
                np.float64(lab1[q]), np.float64(lab1[q + 1]), np.float64(lab1[q + 2]),
                np.float64(lab2[q]), np.float64(lab2[q + 1]), np.float64(lab2[q + 2]),
            )


def delta_e2000_pairs(lab1: np.ndarray, lab2: np.ndarray) -> np.ndarray:
    """CIEDE2000 in float64 for arrays of CIELAB values (Sharma et al. 2005).

    Parameters
    ----------
    lab1, lab2 : ndarray, shape (..., 3)
        CIELAB values (reference, sample).

    Returns
    -------
    ndarray, float64, shape (...)
        ΔE00 with kL = kC = kH = 1.
    """
    a = np.asarray(lab1, dtype=np.float64)
    b = np.asarray(lab2, dtype=np.float64)
    if a.shape != b.shape or a.shape[-1] != 3:
        raise InvalidInput(f"CIELAB arrays must have equal shapes (..., 3): {a.shape} vs {b.shape}")
    out = np.empty(a.shape[:-1], np.float64)
    _de2000_flat(
        np.ascontiguousarray(a).reshape(-1), np.ascontiguousarray(b).reshape(-1),
        out.reshape(-1),
    )
    return out


def delta_e2000_map(lab1: np.ndarray, lab2: np.ndarray) -> np.ndarray:
    """Per-pixel CIEDE2000 map (float64 arithmetic, float32 result).

    Parameters
    ----------
    lab1, lab2 : ndarray, shape (H, W, 3)
        CIELAB images.

    Returns
    -------
    ndarray, float32, shape (H, W)
        ΔE00 (same kernel as :func:`delta_e2000_pairs`).
    """
    a = np.ascontiguousarray(lab1, dtype=np.float32)
    b = np.ascontiguousarray(lab2, dtype=np.float32)
    if a.shape != b.shape or a.shape[-1] != 3:
        raise InvalidInput(f"CIELAB arrays must have equal shapes (..., 3): {a.shape} vs {b.shape}")
    out = np.empty(a.shape[:-1], np.float32)
    _de2000_flat(a.reshape(-1), b.reshape(-1), out.reshape(-1))
    return out


def _display_to_ictcp(display: np.ndarray, white_cd_m2: float) -> np.ndarray:
    import colour

    lin709 = srgb_decode(display).astype(np.float64) * white_cd_m2
    m = colour.matrix_RGB_to_RGB(
        colour.RGB_COLOURSPACES["sRGB"], colour.RGB_COLOURSPACES["ITU-R BT.2020"]
    )
    lin2020 = lin709 @ m.T
    return colour.RGB_to_ICtCp(lin2020, method="ITU-R BT.2100-2 PQ")


def delta_e_itp_map(
    display1: np.ndarray, display2: np.ndarray, white_cd_m2: float = DISPLAY_WHITE_CD_M2
) -> np.ndarray:
    """ΔE_ITP per pixel (ITU-R BT.2124-0) of two sRGB display images.

    Display model: the sRGB display values are decoded to linear Rec.709 RGB,
    display white (RGB = 1) is assumed to emit ``white_cd_m2`` cd/m^2
    (default 100, the sRGB reference display luminance of IEC 61966-2-1 is
    80; 100 cd/m^2 is the SDR reference white of ITU-R BT.2035/BT.2408
    practice), converted to BT.2020 primaries and PQ-encoded (SMPTE ST 2084)
    to ICtCp (BT.2100-2).  ``ΔE_ITP = 720 sqrt(ΔI^2 + ΔT^2 + ΔP^2)`` with
    ``T = 0.5 Ct``; 1 is about one just-noticeable difference.

    Parameters
    ----------
    display1, display2 : ndarray, shape (H, W, 3)
        sRGB-encoded display images in [0, 1].
    white_cd_m2 : float
        Absolute luminance of display white in cd/m^2.

    Returns
    -------
    ndarray, float32, shape (H, W)
    """
    import colour

    i1 = _display_to_ictcp(display1, white_cd_m2)
    i2 = _display_to_ictcp(display2, white_cd_m2)
    return np.asarray(colour.difference.delta_E_ITP(i1, i2), dtype=np.float32)
