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

__all__ = [
    "DisplaySettings",
    "to_display",
    "exposure_scale",
    "luminance",
    "srgb_encode",
    "srgb_decode",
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
            raise ValueError(
                f"DisplaySettings.percentile must be in (0, 100], got {self.percentile}"
            )
        if self.exposure is not None and not (np.isfinite(self.exposure) and self.exposure > 0):
            raise ValueError(
                f"DisplaySettings.exposure must be finite and > 0, got {self.exposure}"
            )

    def as_dict(self) -> dict:
        """Return the settings as a JSON-serialisable dict."""
        return asdict(self)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Rec.709 relative luminance.

    Parameters
    ----------
    rgb : ndarray, shape (..., 3)
        Linear RGB (Rec.709 primaries).

    Returns
    -------
    ndarray, shape (...), float32
        ``Y = 0.2126 R + 0.7152 G + 0.0722 B`` (ITU-R BT.709-6).
    """
    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    out = np.empty(rgb.shape[:-1], np.float32)
    _luma(rgb.reshape(-1, 3), REC709_LUMA, out.reshape(-1))
    return out


@nb.njit(parallel=True, cache=True, fastmath=True)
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
        Encoded values ``12.92 L`` (L <= 0.0031308) or ``1.055 L^(1/2.4) - 0.055``.
    """
    x = np.array(linear, dtype=np.float32, ndmin=1)  # copy
    np.clip(x, 0.0, 1.0, out=x)
    v = np.power(x, np.float32(1.0 / 2.4))
    v *= np.float32(1.055)
    v -= np.float32(0.055)
    np.multiply(x, np.float32(12.92), out=v, where=x <= np.float32(0.0031308))
    return v.reshape(np.shape(linear))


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


def _check_pair(ref: np.ndarray, test: np.ndarray, mask: np.ndarray | None):
    ref = np.asarray(ref)
    test = np.asarray(test)
    if ref.ndim != 3 or ref.shape[2] != 3:
        raise ValueError(f"reference must have shape (H, W, 3), got {ref.shape}")
    if test.shape != ref.shape:
        raise ValueError(f"shape mismatch: reference {ref.shape} vs test {test.shape}")
    for name, a in (("reference", ref), ("test", test)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} image contains NaN or Inf values")
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != ref.shape[:2]:
            raise ValueError(f"mask shape {mask.shape} does not match image shape {ref.shape[:2]}")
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
    y = luminance(ref_linear)
    sel = y[mask] if mask is not None else y.ravel()
    yp = float(np.percentile(sel, settings.percentile)) if sel.size else 0.0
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
    ref, test, mask = _check_pair(ref_linear, test_linear, mask)
    s, info = exposure_scale(ref, mask, settings)
    s32 = np.float32(s)
    ref_srgb = srgb_encode(np.multiply(ref, s32, dtype=np.float32))
    test_srgb = srgb_encode(np.multiply(test, s32, dtype=np.float32))
    info.update(
        {
            "clip": [0.0, 1.0],
            "encoding": "sRGB IEC 61966-2-1",
            "luminance": "Rec.709 (0.2126, 0.7152, 0.0722)",
            "exposure_from": "reference",
        }
    )
    return ref_srgb, test_srgb, info
