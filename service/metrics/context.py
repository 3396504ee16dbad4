"""Inputs of a comparison and their shared intermediates.

:class:`PreparedReference` is the reference side (validated linear image, exposure, display,
luma and CIELAB images), computed once and shared by many comparisons;
:class:`MetricContext` is one comparison: a prepared reference, a test image, a region, and a
memo of intermediates (display images, CIELAB, luma, per-pixel maps) that several metrics and
maps share, so e.g. ΔE2000 and C-SSIM convert to CIELAB once.
"""

from __future__ import annotations

import copy
import threading

import numpy as np

from brdfdiff.display import (
    DisplaySettings,
    check_images,
    display_info_extra,
    encode_scaled,
    exposure_scale,
    luma,
)
from brdfdiff.errors import InvalidInput
from brdfdiff.validation import check_choice

from . import color

#: Where the image metrics are computed: the whole image (as the paper) or the lit pixels.
REGIONS = ("image", "lit")

__all__ = ["MetricContext", "PreparedReference", "DEFAULT_DISPLAY"]

DEFAULT_DISPLAY = DisplaySettings()


def _exposure(ref_linear, mask, settings):
    s, info = exposure_scale(ref_linear, mask, settings)
    info.update(display_info_extra())
    return s, info


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class PreparedReference:
    """The reference side of comparisons, computed once and shared by many test images.

    Holds the validated linear reference, its exposure (Sec. "Display" of
    :mod:`brdfdiff.display`: the exposure depends on the reference alone) and, on first use, its
    display image, display luma and CIELAB from the same fused pass
    (:func:`brdfdiff.metrics.color.display_lab`) that :meth:`MetricContext.prime_lab` runs, so a
    context built with :meth:`MetricContext.from_prepared` gives bit-identical metric values.
    Safe to share between threads; its arrays are read-only.

    Parameters
    ----------
    ref_linear : ndarray, shape (H, W, 3)
        Linear reference render.
    mask : ndarray of bool, shape (H, W), or None
        Lit pixels.
    display : DisplaySettings
        Display transform settings.
    missing : ndarray of bool, shape (H, W), optional
        Pixels whose reference value is no measurement (a lookup of a missing bin of a
        measured file, :func:`brdfdiff.engine.missing_pixels`).  They are taken out of
        ``mask``, so the exposure (and HDR-FLIP's exposures) come from measured pixels only;
        the caller sets their linear value (0).  None (the default): no pixel is missing and
        nothing changes.

    Attributes
    ----------
    missing : ndarray of bool (H, W), or None
        ``missing`` as given (None when it selects no pixel).
    """

    def __init__(self, ref_linear, mask, display: DisplaySettings = DEFAULT_DISPLAY,
                 missing=None):
        ref, _, mask = check_images(ref_linear, ref_linear, mask)
        self.linear = _frozen(ref.astype(np.float32))
        self.missing = None
        if missing is not None and np.any(missing):
            self.missing = _frozen(np.array(missing, dtype=bool))
            if mask is not None:
                mask = mask & ~self.missing
        self.mask = None if mask is None else _frozen(mask.copy())
        self.settings = display
        self._lock = threading.Lock()
        self._exposure = None
        self._display_lab = None

    def exposure(self) -> tuple[float, dict]:
        """(scale, info) of the display transform (info is shared: do not modify)."""
        with self._lock:
            if self._exposure is None:
                self._exposure = _exposure(self.linear, self.mask, self.settings)
            return self._exposure

    def display_lab(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(srgb (H, W, 3), luma (H, W), CIELAB (H, W, 3)) of the reference, float32."""
        s, _ = self.exposure()
        with self._lock:
            if self._display_lab is None:
                self._display_lab = tuple(_frozen(a) for a in color.display_lab(self.linear, s))
            return self._display_lab

    def nbytes(self) -> int:
        """Bytes held by the arrays (the linear image, plus the display ones once computed)."""
        extra = sum(a.nbytes for a in self._display_lab) if self._display_lab else 0
        mask = self.mask.nbytes if self.mask is not None else 0
        missing = self.missing.nbytes if self.missing is not None else 0
        return int(self.linear.nbytes + mask + missing + extra)

    def blanked(self, pixels: np.ndarray) -> PreparedReference:
        """A copy whose linear image is 0 at ``pixels`` (those left out because the *test*
        has no measurement there), with this one's mask, settings and exposure: the exposure
        depends on the reference alone.  Not meant for the reference cache.

        Parameters
        ----------
        pixels : ndarray of bool, shape (H, W)

        Returns
        -------
        PreparedReference
        """
        out = PreparedReference.__new__(PreparedReference)
        linear = self.linear.copy()
        linear[pixels] = 0.0
        out.linear = _frozen(linear)
        out.missing, out.mask, out.settings = self.missing, self.mask, self.settings
        out._lock = threading.Lock()
        out._exposure = self.exposure()
        out._display_lab = None
        return out


class MetricContext:
    """Inputs of one comparison plus lazily computed shared intermediates.

    Parameters
    ----------
    ref_linear, test_linear : ndarray, shape (H, W, 3)
        Linear renders (converted to float32).
    mask : ndarray of bool, shape (H, W), or None
        Lit pixels (exposure percentile, ``region="lit"``, HDR-FLIP exposures).
    region : {"image", "lit"}
        Evaluation region: the whole image, or the pixels of ``mask`` (windowed metrics still
        use all pixels inside each window but average only over masked window centres).
    display : DisplaySettings
        Display transform settings.
    excluded : ndarray of bool, shape (H, W), optional
        Pixels left out of the region whichever it is (no measurement in the reference or the
        test BRDF: :func:`brdfdiff.engine.compare`).  Every statistic skips them, as it skips
        the pixels outside ``mask`` for ``region="lit"``; a window of SSIM, MS-SSIM, C-SSIM or
        FLIP still reads their image values (the engine sets them to 0 in both images).  None
        or no pixel: the region as without it.

    Attributes
    ----------
    excluded : ndarray of bool (H, W), or None
        As given (None when it selects no pixel).
    missing_pixels : int
        Number of pixels of ``excluded``.

    Raises
    ------
    ValueError
        Bad shapes, NaN/Inf, bad region, or ``region="lit"`` without a (non-empty) mask.
    """

    def __init__(self, ref_linear, test_linear, mask, region="image",
                 display: DisplaySettings = DEFAULT_DISPLAY, excluded=None):
        check_choice("region", region, REGIONS)  # the one check of a region
        self._setup(PreparedReference(ref_linear, mask, display), test_linear, region,
                    excluded)

    @classmethod
    def from_prepared(cls, reference: PreparedReference, test_linear,
                      region: str = "image", excluded=None) -> MetricContext:
        """A context whose reference-side intermediates come from ``reference``.

        ``MetricContext(ref, test, mask, region, display)`` is this with a fresh
        ``PreparedReference(ref, mask, display)``, so both give the same values; here only the
        test image is validated and converted.

        Raises
        ------
        ValueError
            Bad region, or a test image that is not (H, W, 3) of the reference's shape or has
            NaN/Inf values.
        """
        ctx = cls.__new__(cls)
        ctx._setup(reference, test_linear, region, excluded)
        return ctx

    def _setup(self, prepared: PreparedReference, test_linear, region: str,
               excluded=None) -> None:
        check_choice("region", region, REGIONS)  # the one check of a region
        ref = prepared.linear
        test = np.asarray(test_linear)
        if test.shape != ref.shape:
            raise InvalidInput(f"shape mismatch: reference {ref.shape} vs test {test.shape}")
        if not np.issubdtype(test.dtype, np.number):
            raise InvalidInput(f"test image must be numeric, got dtype {test.dtype}")
        if not np.all(np.isfinite(test)):
            raise InvalidInput("test image contains NaN or Inf values")
        self.ref_linear = ref
        self.test_linear = test.astype(np.float32, copy=False)
        self.mask = prepared.mask
        if region == "lit":
            if self.mask is None:
                raise InvalidInput("region='lit' needs a mask")
            if not self.mask.any():
                raise InvalidInput("region='lit': the mask selects no pixels")
        self.region = region
        self.settings = prepared.settings
        self._prepared = prepared
        self._memo: dict = {}
        self.excluded = None
        self.missing_pixels = 0
        self._sel = self.mask if region == "lit" else None
        if excluded is not None:
            excluded = np.asarray(excluded, dtype=bool)
            if excluded.shape != ref.shape[:2]:
                raise InvalidInput(f"excluded pixels: shape {excluded.shape}, expected "
                                   f"{ref.shape[:2]}")
            n = int(np.count_nonzero(excluded))
            if n:
                self.excluded, self.missing_pixels = excluded, n
                self._sel = ~excluded if self._sel is None else self._sel & ~excluded
                if not self._sel.any():
                    raise InvalidInput(f"region {region!r}: no pixel left once the {n} pixels "
                                       "without a measurement are left out")

    @property
    def sel(self) -> np.ndarray | None:
        """Pixel selection for statistics (None = whole image): ``mask`` for
        ``region="lit"``, less the ``excluded`` pixels when there are any."""
        return self._sel

    def memo(self, key, fn):
        """``fn()``, computed once per context under ``key`` (shared intermediates, maps)."""
        if key not in self._memo:
            self._memo[key] = fn()
        return self._memo[key]

    def _exposure(self):
        s, info = self._prepared.exposure()
        return s, copy.deepcopy(info)  # the prepared record is shared between contexts

    def _disp(self):
        # = to_display(ref, test, mask, settings), without re-validating the inputs
        s, info = self._exposure()
        return self._prepared.display_lab()[0], encode_scaled(self.test_linear, s), info

    def prime_lab(self) -> None:
        """Compute the test's display image, luma and CIELAB in one fused pass (same values as
        the lazy properties), unless the display image was already computed."""
        if "display" in self._memo:
            return
        s, info = self._exposure()
        r_srgb, r_luma, r_lab = self._prepared.display_lab()
        t_srgb, t_luma, t_lab = color.display_lab(self.test_linear, s)
        self._memo["display"] = (r_srgb, t_srgb, info)
        self._memo.setdefault("luma", (r_luma, t_luma))
        self._memo.setdefault("lab", (r_lab, t_lab))

    @property
    def display(self):
        """(ref_srgb, test_srgb, info), equal to :func:`brdfdiff.display.to_display`."""
        return self.memo("display", self._disp)

    @property
    def display_info(self) -> dict:
        return self.display[2]

    def display_info_if_computed(self) -> dict | None:
        """The display-transform record if some metric or map used the display images."""
        return self._memo["display"][2] if "display" in self._memo else None

    @property
    def lab(self):
        """CIELAB (D65) of both display images, float32 (H, W, 3) each."""
        return self.memo("lab", lambda: (self._prepared.display_lab()[2],
                                         color.srgb_to_lab(self.display[1])))

    @property
    def luma(self):
        """Display luma Y' = 0.2126 R' + 0.7152 G' + 0.0722 B' of both images (H, W)."""
        return self.memo("luma", lambda: (self._prepared.display_lab()[1],
                                          luma(self.display[1])))

    def select(self, m: np.ndarray) -> np.ndarray:
        """Values of a per-pixel map (H, W[, C]) inside the region, flattened."""
        s = self.sel
        return m.reshape(-1) if s is None else m[s].reshape(-1)
