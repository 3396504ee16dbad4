"""Display transform: linear renders -> sRGB-encoded display images.

The two renders being compared are linear, scene-referred RGB (Rec.709 /
sRGB primaries).  Display-referred metrics (PSNR, SSIM, CIELAB ΔE, C-SSIM,
LDR-FLIP) need both images on one common display, so the transform is:

1. **Exposure** ``s`` from the *reference* image only: by default the
   ``percentile``-th percentile (99 %) of the Rec.709 luminance
   ``Y = 0.2126 R + 0.7152 G + 0.0722 B`` (ITU-R BT.709-6, item 3.2) over the
   given pixel mask (the lit pixels) is mapped to 1, i.e. ``s = 1 / Y_p``.
   An explicit ``exposure`` overrides it.  If ``Y_p <= 0`` (black reference)
   ``s = 1`` is used and recorded.
2. The **same** scale ``s`` is applied to the test image, so a brighter test
   image is displayed brighter (differences are not normalised away).
3. **Clipping** to [0, 1] (display white = 1).
4. **sRGB encoding** (IEC 61966-2-1:1999, eq. 5 of the annex):
   ``V = 12.92 L`` for ``L <= 0.0031308``, ``V = 1.055 L^(1/2.4) - 0.055``
   otherwise.

This module is purely numeric (no I/O).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numba as nb
import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.kernel_cache import kernel
from brdfdiff.lut import cbrt_unit

__all__ = [
    "DisplaySettings",
    "to_display",
    "exposure_scale",
    "luma",
    "srgb_encode",
    "srgb_decode",
    "quantize_uint8",
    "REC709_LUMA",
]

#: Rec.709 / sRGB relative luminance weights (ITU-R BT.709-6, item 3.2).
REC709_LUMA = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


@dataclass(frozen=True)
class DisplaySettings:
    """Settings of the display transform.

    Parameters
    ----------
    percentile : float
        Percentile in (0, 100] of the reference luminance (over the mask)
        that is mapped to display white 1.  Default 99.
    exposure : float or None
        Explicit linear scale ``s`` applied to both images; overrides the
        percentile rule when given.  Must be finite and > 0.
    """

    percentile: float = 99.0
    exposure: float | None = None

    def __post_init__(self) -> None:
        if not (0.0 < float(self.percentile) <= 100.0):
            raise InvalidInput(
                f"DisplaySettings.percentile must be in (0, 100], got {self.percentile}"
            )
        if self.exposure is not None and not (np.isfinite(self.exposure) and self.exposure > 0):
            raise InvalidInput(
                f"DisplaySettings.exposure must be finite and > 0, got {self.exposure}"
            )

    def as_dict(self) -> dict:
        """Return the settings as a JSON-serialisable dict."""
        return asdict(self)


def luma(rgb: np.ndarray) -> np.ndarray:
    """The Rec. 709 weighted sum ``0.2126 R + 0.7152 G + 0.0722 B`` (ITU-R BT.709-6).

    Of linear RGB it is the relative luminance Y; of gamma-encoded (display) RGB it is luma
    Y' (what the structural metrics compare).  One function for both: the weights are the
    same, the meaning follows the input.

    Parameters
    ----------
    rgb : ndarray, shape (..., 3)
        RGB, Rec. 709 primaries (linear, or display-encoded).

    Returns
    -------
    ndarray, shape (...), float32
    """
    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    out = np.empty(rgb.shape[:-1], np.float32)
    _luma(rgb.reshape(-1, 3), REC709_LUMA, out.reshape(-1))
    return out


@kernel(parallel=True, fastmath=True)
def _luma(rgb, w, out):
    for p in nb.prange(rgb.shape[0]):
        out[p] = w[0] * rgb[p, 0] + w[1] * rgb[p, 1] + w[2] * rgb[p, 2]


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """sRGB transfer function (IEC 61966-2-1), linear [0,1] -> encoded [0,1].

    Parameters
    ----------
    linear : ndarray
        Linear values; clipped to [0, 1] first.

    Returns
    -------
    ndarray, float32
        Encoded values ``12.92 L`` (L <= 0.0031308) or ``1.055 L^(1/2.4) - 0.055``
        (absolute error < 2e-7 against float64).
    """
    x = np.array(linear, dtype=np.float32, ndmin=1)  # copy
    flat = x.reshape(-1)
    _encode_scaled(flat, np.float32(1.0), flat)
    return flat.reshape(np.shape(linear))


@kernel(inline="always", fastmath=True, error_model="numpy")
def _srgb_enc1(x):
    """sRGB encoding of one clipped linear value x in [0, 1] (float32).

    ``L^(1/2.4) = y * y^(1/4)`` with ``y = L^(1/3)`` (table + one Newton step,
    relative error ~ 1e-7), so the loop vectorises (sqrt instead of powf; the
    table is a global constant, so the gathers cannot alias the output).
    """
    y = cbrt_unit(x)  # brdfdiff.lut
    v = np.float32(1.055) * (y * np.sqrt(np.sqrt(y))) - np.float32(0.055)
    return v if x > np.float32(0.0031308) else x * np.float32(12.92)


@kernel(inline="always", fastmath=True)
def _clip01(x):
    return min(max(x, np.float32(0.0)), np.float32(1.0))


@kernel(parallel=True, fastmath=True, error_model="numpy")
def _encode_scaled(src, s, out):
    # out = srgb_encode(clip(s * src, 0, 1)), flat float32 arrays, in chunks
    n = src.shape[0]
    nchunk = (n + 4095) // 4096
    for c in nb.prange(nchunk):
        lo = c * 4096
        hi = min(lo + 4096, n)
        for p in range(lo, hi):
            out[p] = _srgb_enc1(_clip01(src[p] * s))


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """Inverse sRGB transfer function (IEC 61966-2-1), encoded -> linear.

    Parameters
    ----------
    encoded : ndarray
        sRGB-encoded values in [0, 1].

    Returns
    -------
    ndarray, float32
        ``V / 12.92`` (V <= 0.04045) or ``((V + 0.055) / 1.055)^2.4``.
    """
    v = np.asarray(encoded, dtype=np.float32)
    hi = np.power((np.maximum(v, 0.04045) + 0.055) / 1.055, np.float32(2.4))
    return np.where(v <= 0.04045, v / 12.92, hi).astype(np.float32, copy=False)


def check_images(ref: np.ndarray, test: np.ndarray, mask: np.ndarray | None = None):
    """Check two (H, W, 3) images and an optional (H, W) mask.

    The one validator of image pairs: the display transform, the metrics and FLIP call it.

    Returns
    -------
    ref, test : ndarray
        The inputs as arrays (no copy).
    mask : ndarray of bool or None

    Raises
    ------
    ValueError
        On non-(H, W, 3) or non-numeric input, a shape mismatch, NaN/Inf values or a mask of
        the wrong shape.
    """
    ref = np.asarray(ref)
    test = np.asarray(test)
    if ref.ndim != 3 or ref.shape[2] != 3:
        raise InvalidInput(f"reference must have shape (H, W, 3), got {ref.shape}")
    if test.shape != ref.shape:
        raise InvalidInput(f"shape mismatch: reference {ref.shape} vs test {test.shape}")
    for name, a in (("reference", ref), ("test", test)):
        if not np.issubdtype(a.dtype, np.number):
            raise InvalidInput(f"{name} image must be numeric, got dtype {a.dtype}")
        if not np.all(np.isfinite(a)):
            raise InvalidInput(f"{name} image contains NaN or Inf values")
    if mask is not None:
        mask = np.asarray(mask)
        if mask.shape != ref.shape[:2]:
            raise InvalidInput(f"mask shape {mask.shape} does not match image shape "
                               f"{ref.shape[:2]}")
        mask = mask.astype(bool)
    return ref, test, mask


def exposure_scale(
    ref_linear: np.ndarray, mask: np.ndarray | None, settings: DisplaySettings = DisplaySettings()
) -> tuple[float, dict]:
    """Exposure scale ``s`` of the display transform (see module docstring).

    Parameters
    ----------
    ref_linear : ndarray, shape (H, W, 3)
        Linear reference render.
    mask : ndarray of bool, shape (H, W), or None
        Pixels used for the percentile (lit pixels); None = all pixels.
    settings : DisplaySettings
        Percentile / explicit exposure.

    Returns
    -------
    scale : float
        Linear scale applied to both images.
    info : dict
        ``exposure_scale``, ``exposure_source`` ("explicit", "percentile" or
        "fallback_black"), ``percentile``, ``percentile_luminance``.
    """
    if settings.exposure is not None:
        s = float(settings.exposure)
        return s, {
            "exposure_scale": s,
            "exposure_source": "explicit",
            "percentile": None,
            "percentile_luminance": None,
        }
    sel = _masked_luminance(ref_linear, mask)
    yp = float(percentile_exact(sel, settings.percentile)) if sel.size else 0.0
    if yp > 0.0 and np.isfinite(yp):
        s, src = 1.0 / yp, "percentile"
    else:
        s, src = 1.0, "fallback_black"
    return s, {
        "exposure_scale": s,
        "exposure_source": src,
        "percentile": float(settings.percentile),
        "percentile_luminance": yp,
    }


def to_display(
    ref_linear: np.ndarray,
    test_linear: np.ndarray,
    mask: np.ndarray | None = None,
    settings: DisplaySettings = DisplaySettings(),
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Map two linear renders to sRGB display images with one common exposure.

    Parameters
    ----------
    ref_linear, test_linear : ndarray, shape (H, W, 3)
        Linear RGB renders (Rec.709 primaries, arbitrary units, finite).
    mask : ndarray of bool, shape (H, W), or None
        Lit pixels used for the exposure percentile; None = whole image.
    settings : DisplaySettings
        Display settings.

    Returns
    -------
    ref_srgb, test_srgb : ndarray, float32, shape (H, W, 3)
        ``srgb_encode(clip(s * image, 0, 1))`` in [0, 1].
    info : dict
        Display model description: ``exposure_scale`` and its source, the
        percentile used, ``clip`` = [0, 1], ``encoding`` = "sRGB IEC 61966-2-1",
        ``luminance`` = "Rec.709".

    Raises
    ------
    ValueError
        On shape mismatch or non-finite values.
    """
    ref, test, mask = check_images(ref_linear, test_linear, mask)
    s, info = exposure_scale(ref, mask, settings)
    ref_srgb = encode_scaled(ref, s)
    test_srgb = encode_scaled(test, s)
    info.update(display_info_extra())
    return ref_srgb, test_srgb, info


def display_info_extra() -> dict:
    """The fixed part of the display-model description of :func:`to_display`."""
    return dict(
        {
            "clip": [0.0, 1.0],
            "encoding": "sRGB IEC 61966-2-1",
            "luminance": "Rec.709 (0.2126, 0.7152, 0.0722)",
            "exposure_from": "reference",
        }
    )


def encode_scaled(linear: np.ndarray, s: float) -> np.ndarray:
    """``srgb_encode(clip(float32(s) * linear, 0, 1))`` in one pass (float32)."""
    a = np.ascontiguousarray(linear, dtype=np.float32)
    out = np.empty(a.shape, np.float32)
    _encode_scaled(a.reshape(-1), np.float32(s), out.reshape(-1))
    return out



# --- exact order statistics (radix selection) --------------------------------------------


@kernel(parallel=True, fastmath=True)
def _masked_luma(rgb, mask, w, out):
    # Rec.709 luminance of the masked pixels, compacted in pixel order
    # (mask: uint8 (n,) or size 0 = all pixels); returns the count.
    n = rgb.shape[0]
    if mask.size == 0:
        for p in nb.prange(n):
            out[p] = w[0] * rgb[p, 0] + w[1] * rgb[p, 1] + w[2] * rgb[p, 2]
        return n
    k = 0
    for p in range(n):
        if mask[p]:
            out[k] = w[0] * rgb[p, 0] + w[1] * rgb[p, 1] + w[2] * rgb[p, 2]
            k += 1
    return k


def _masked_luminance(rgb: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """``luma(rgb)[mask]`` (or all pixels) of linear RGB, i.e. its relative luminance,
    float32, the same values as :func:`luma`."""
    a = np.ascontiguousarray(rgb, dtype=np.float32).reshape(-1, 3)
    out = np.empty(a.shape[0], np.float32)
    m = np.zeros(0, np.uint8) if mask is None else \
        np.ascontiguousarray(mask, dtype=bool).reshape(-1).view(np.uint8)
    k = _masked_luma(a, m, REC709_LUMA, out)
    return out[:k]


@kernel(inline="always")
def _fkey(b):
    # IEEE-754 float32 bits -> unsigned key with the same order as the floats
    if b & np.uint32(0x80000000):
        return ~b
    return b | np.uint32(0x80000000)


@kernel(inline="always")
def _unkey(k):
    if k & np.uint32(0x80000000):
        return k & np.uint32(0x7FFFFFFF)
    return ~k


@kernel
def _find_rank(hist, rank):
    # bucket b holding the element of 0-based rank `rank`, and the rank within b
    c = 0
    for b in range(hist.shape[0]):
        if c + hist[b] > rank:
            return b, rank - c
        c += hist[b]
    return hist.shape[0] - 1, 0


@kernel(nogil=True)  # nogil: service worker threads overlap here
def order_stats2(vals, k0, k1):
    """The k0-th and k1-th smallest (0-based) of float32 ``vals`` (exact, O(n)).

    Two-level radix selection on the order-preserving 32-bit keys: a
    histogram of the upper 16 bits, then of the lower 16 bits inside the
    bucket(s) holding the ranks.  NaN-free input.
    """
    u = vals.view(np.uint32)
    n = u.shape[0]
    hist = np.zeros(65536, np.int64)
    for p in range(n):
        hist[_fkey(u[p]) >> np.uint32(16)] += 1
    b0, r0 = _find_rank(hist, k0)
    b1, r1 = _find_rank(hist, k1)
    h0 = np.zeros(65536, np.int64)
    h1 = np.zeros(65536, np.int64)
    ub0 = np.uint32(b0)
    ub1 = np.uint32(b1)
    for p in range(n):
        key = _fkey(u[p])
        hb = key >> np.uint32(16)
        if hb == ub0:
            h0[key & np.uint32(0xFFFF)] += 1
        if hb == ub1:
            h1[key & np.uint32(0xFFFF)] += 1
    l0, _ = _find_rank(h0, r0)
    l1, _ = _find_rank(h1, r1)
    res = np.empty(2, np.uint32)
    res[0] = _unkey((ub0 << np.uint32(16)) | np.uint32(l0))
    res[1] = _unkey((ub1 << np.uint32(16)) | np.uint32(l1))
    f = res.view(np.float32)
    return f[0], f[1]


def percentile_exact(vals: np.ndarray, q: float, dtype=None):
    """``np.percentile(vals, q)`` (method "linear") of a float32 1-D array, bit for bit.

    The two neighbouring order statistics come from :func:`order_stats2`
    (O(n), no sort/partition of a copy); the interpolation repeats numpy's
    arithmetic (``a + (b - a) t``, or ``b - (b - a)(1 - t)`` for t >= 0.5).
    ``dtype`` = float64 gives ``np.percentile(vals.astype(np.float64), q)``.
    """
    v = np.ascontiguousarray(vals, dtype=np.float32).reshape(-1)
    n = v.shape[0]
    if n == 0:
        raise InvalidInput("percentile of an empty array")
    dt = np.float32 if dtype is None else np.dtype(dtype).type
    vi = (n - 1) * np.true_divide(np.float64(q), 100)
    if vi >= n - 1:
        k0 = k1 = n - 1
    else:
        k0 = int(np.floor(vi))
        k1 = k0 + 1
    a, b = order_stats2(v, k0, k1)
    if k0 == k1:
        return dt(b)
    gamma = float(vi - np.floor(vi))
    a, b = dt(a), dt(b)
    d = b - a
    if gamma >= 0.5:
        return dt(b - d * dt(1 - gamma))
    return dt(a + d * dt(gamma))


@kernel(parallel=True)
def _quantize(x, lo, hi, scale, out):
    # lo, hi, scale have x's dtype: float32 input is clipped and scaled in float32, float64
    # in float64, as numpy's expression does
    for k in nb.prange(x.shape[0]):
        out[k] = np.uint8(np.rint(min(max(x[k], lo), hi) * scale))


def quantize_uint8(display: np.ndarray) -> np.ndarray:
    """8-bit code values of a display image: ``rint(clip(x, 0, 1) * 255)``.

    The one quantisation of every PNG brdfdiff writes (renders, maps, the blind-spot picture,
    the gate's images).  Equal to the numpy expression (round half to even, in the input's
    float precision: float32 stays float32, float64 stays float64), in one pass without
    temporaries.

    Parameters
    ----------
    display : ndarray, any shape
        Display values (nominally [0, 1]; clipped), float32 or float64 (another dtype is
        read as float32).

    Returns
    -------
    ndarray of uint8, same shape
    """
    x = np.asarray(display)
    if x.dtype != np.float64:
        x = x.astype(np.float32, copy=False)
    x = np.ascontiguousarray(x)
    t = x.dtype.type
    out = np.empty(x.shape, np.uint8)
    _quantize(x.reshape(-1), t(0.0), t(1.0), t(255.0), out.reshape(-1))
    return out
