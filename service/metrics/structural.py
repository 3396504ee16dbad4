"""Structural metrics of the display images: SSIM, MS-SSIM (display luma), C-SSIM (CIELAB).

Fast: numba kernels of :mod:`brdfdiff.metrics.ssim`.  SSIM's reference is scikit-image's
``structural_similarity`` with the same semantics (Gaussian window sigma 1.5 truncated at 3.5,
i.e. 11 x 11, K = (0.01, 0.03), data range 1, population covariances, reflect padding, the mean
over the map cropped by 5 pixels).  MS-SSIM and C-SSIM have no library counterpart among the
dependencies: "reference" runs the fast implementation (the tests check both against
independent implementations written from the papers).
"""

from __future__ import annotations

import numpy as np

from brdfdiff.errors import InvalidInput

from . import ssim
from .base import Implementation, MapStyle, Metric

__all__ = ["SSIM", "MS_SSIM", "C_SSIM", "skimage_ssim_map"]


def _ssim_fast(ctx):
    y1, y2 = ctx.luma
    return ssim.ssim_map(y1, y2, 1.0)


def _ssim_reduce(ctx, m):
    return {"ssim": ssim._crop_mean(m, ctx.sel)}


def skimage_ssim_map(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """SSIM map of two (H, W) images by ``skimage.metrics.structural_similarity`` with our
    SSIM's semantics (the reference implementation; the tests call it too)."""
    from skimage.metrics import structural_similarity

    _, m = structural_similarity(x, y, data_range=1.0, gaussian_weights=True, sigma=1.5,
                                 use_sample_covariance=False, full=True)
    return m


def _ssim_reference(ctx):
    return skimage_ssim_map(*ctx.luma)


def _ssim_reference_reduce(ctx, m):
    # skimage's mean: the map cropped by the window radius (restricted to the region)
    p = ssim.WINDOW_RADIUS
    c = np.asarray(m, np.float64)[p:-p, p:-p]
    if ctx.sel is not None:
        c = c[ctx.sel[p:-p, p:-p]]
    if c.size == 0:
        raise InvalidInput("region 'lit': no masked pixels inside the SSIM window border")
    return {"ssim": float(c.mean())}


def _ms_ssim(ctx):
    y1, y2 = ctx.luma
    return {"ms_ssim": ssim.ms_ssim(y1, y2, 1.0, ctx.sel)}


def _c_ssim(ctx):
    la, lb = ctx.lab
    return {"c_ssim": ssim.cid(la, lb, ctx.sel)}


SSIM = Metric(
    name="ssim", direction="higher", value_range=(-1.0, 1.0), input="display",
    reference="Wang et al. IEEE TIP 13(4) 2004; on display luma, Gaussian sigma 1.5, "
              "K=(0.01,0.03), data range 1 (= skimage structural_similarity)",
    fast=Implementation("brdfdiff", "numba", map=_ssim_fast, reduce=_ssim_reduce),
    reference_implementation=Implementation(
        "scikit-image", "skimage.metrics.structural_similarity(gaussian_weights=True, "
        "sigma=1.5, use_sample_covariance=False, data_range=1)",
        map=_ssim_reference, reduce=_ssim_reference_reduce),
    reference_tolerance=2e-5,
    map_style=MapStyle((0.0, 1.0), "magma", "SSIM map of display luma (1 = equal)"),
)

MS_SSIM = Metric(
    name="ms_ssim", direction="higher", value_range=(0.0, 1.0), input="display",
    reference="Wang, Simoncelli, Bovik, Asilomar 2003; display luma",
    fast=Implementation("brdfdiff", "numba", values=_ms_ssim),
)

C_SSIM = Metric(
    name="c_ssim", direction="lower", value_range=(0.0, 1.0), input="display",
    reference="CID of Lissner et al. IEEE TIP 22(2) 2013 (CID_advanced.m defaults); "
              "CIELAB instead of LAB2000HL, no S-CIELAB filtering",
    fast=Implementation("brdfdiff", "numba", values=_c_ssim, needs=frozenset({"lab"})),
)
