"""Separable 1-D correlation filters (numba, float32, multi-threaded).

Used for the Gaussian windows of SSIM / MS-SSIM / C-SSIM and the CSF and
feature filters of FLIP.  Boundary modes follow :mod:`scipy.ndimage`:

* ``REFLECT`` (scipy ``mode="reflect"``, half-sample symmetric ``dcba|abcd|dcba``),
  which is what :func:`skimage.metrics.structural_similarity` uses through
  :func:`scipy.ndimage.gaussian_filter`;
* ``NEAREST`` (scipy ``mode="nearest"``, edge replication), which is the
  ``replicate`` padding of FLIP (Andersson et al. 2020, reference code).

Kernels are applied as correlations: ``out[i] = sum_t k[t] in[i + t - r]``
with ``r = (len(k) - 1) // 2``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from brdfdiff.infra.kernel_cache import kernel

REFLECT = 0
NEAREST = 1


@kernel(inline="always")
def reflect_index(i, n):
    """Index ``i`` of a padded row of ``n`` samples in the row: scipy's "reflect" (half-sample
    symmetric) boundary, valid for any overshoot (the one rule of the filters and of SSIM)."""
    period = 2 * n
    i = i % period
    if i < 0:
        i += period
    if i >= n:
        i = period - 1 - i
    return i


@kernel(inline="always")
def _idx(i, n, mode):
    if mode == NEAREST:
        if i < 0:
            return 0
        if i >= n:
            return n - 1
        return i
    return reflect_index(i, n)


@kernel(parallel=True, fastmath=True)
def _hpass(src, kx, mode, out):
    n_img, h, w = src.shape
    r = (kx.shape[0] - 1) // 2
    for job in nb.prange(n_img * h):
        m = job // h
        i = job - m * h
        row = src[m, i]
        buf = np.empty(w + 2 * r, np.float32)
        for j in range(r):
            buf[j] = row[_idx(j - r, w, mode)]
            buf[w + r + j] = row[_idx(w + j, w, mode)]
        buf[r:r + w] = row
        o = out[m, i]
        o[:] = 0.0
        for t in range(kx.shape[0]):
            kt = kx[t]
            b = buf[t:t + w]
            for j in range(w):
                o[j] += kt * b[j]


@kernel(parallel=True, fastmath=True)
def _vpass(src, ky, mode, out):
    n_img, h, w = src.shape
    r = (ky.shape[0] - 1) // 2
    for job in nb.prange(n_img * h):
        m = job // h
        i = job - m * h
        o = out[m, i]
        o[:] = 0.0
        for t in range(ky.shape[0]):
            kt = ky[t]
            s = src[m, _idx(i + t - r, h, mode)]
            for j in range(w):
                o[j] += kt * s[j]


def sep_filter(stack: np.ndarray, kx: np.ndarray, ky: np.ndarray | None = None,
               mode: int = REFLECT) -> np.ndarray:
    """Separable correlation of a stack of images.

    Parameters
    ----------
    stack : ndarray, shape (N, H, W) or (H, W)
        Images (converted to float32).
    kx : ndarray, shape (2*r+1,)
        Kernel along the columns (x, axis -1).
    ky : ndarray, shape (2*q+1,), optional
        Kernel along the rows (y, axis -2); defaults to ``kx``.
    mode : int
        ``REFLECT`` or ``NEAREST`` boundary handling.

    Returns
    -------
    ndarray, float32, same shape as ``stack``
        Filtered images.
    """
    a = np.ascontiguousarray(stack, dtype=np.float32)
    squeeze = a.ndim == 2
    if squeeze:
        a = a[None]
    kx = np.ascontiguousarray(kx, dtype=np.float32)
    ky = kx if ky is None else np.ascontiguousarray(ky, dtype=np.float32)
    tmp = np.empty_like(a)
    _hpass(a, kx, mode, tmp)
    out = np.empty_like(a)
    _vpass(tmp, ky, mode, out)
    return out[0] if squeeze else out


def hpass(stack: np.ndarray, kx: np.ndarray, mode: int = REFLECT) -> np.ndarray:
    """Filter along x only; see :func:`sep_filter` (shape (N, H, W))."""
    a = np.ascontiguousarray(stack, dtype=np.float32)
    out = np.empty_like(a)
    _hpass(a, np.ascontiguousarray(kx, dtype=np.float32), mode, out)
    return out


def vpass(stack: np.ndarray, ky: np.ndarray, mode: int = REFLECT) -> np.ndarray:
    """Filter along y only; see :func:`sep_filter` (shape (N, H, W))."""
    a = np.ascontiguousarray(stack, dtype=np.float32)
    out = np.empty_like(a)
    _vpass(a, np.ascontiguousarray(ky, dtype=np.float32), mode, out)
    return out


def gaussian_kernel(sigma: float, truncate: float = 3.5) -> np.ndarray:
    """Normalised 1-D Gaussian, exactly as :func:`scipy.ndimage.gaussian_filter`.

    Parameters
    ----------
    sigma : float
        Standard deviation in pixels.
    truncate : float
        Radius ``r = int(truncate * sigma + 0.5)``.

    Returns
    -------
    ndarray, float64, shape (2r+1,)
        ``exp(-x^2 / (2 sigma^2))`` normalised to sum 1.
    """
    r = int(truncate * float(sigma) + 0.5)
    x = np.arange(-r, r + 1, dtype=np.float64)
    k = np.exp(-0.5 * x * x / (sigma * sigma))
    return k / k.sum()
