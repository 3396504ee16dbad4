"""Fused reductions over image pairs (numba), for the pixel-wise error metrics.

``mean_squared_difference`` computes ``mean((a - b)^2)`` over all pixels and channels, or over
the pixels of a selection mask, in one pass and without temporaries (the numpy expression
``np.mean(np.square(a[sel] - b[sel], dtype=np.float64))`` allocates three arrays of the image's
size).  The difference is formed in float32, as numpy does for float32 inputs, and squared and
summed in float64, in fixed blocks added in a fixed order, so the value does not depend on the
number of threads.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.kernel_cache import kernel

__all__ = ["mean_squared_difference"]


_BLOCK = 4096  # pixels per partial sum


@kernel(parallel=True, nogil=True, fastmath={"reassoc", "contract"})
def _sum_sq_diff(a, b, sel, channels):
    # a, b: flat float32 (P * channels,); sel: flat bool (P,) or empty (= all pixels).
    # Fixed blocks summed in a fixed order: the result does not depend on the thread count
    # (reassociation only inside a block lets the loops vectorise).
    n_px = a.shape[0] // channels
    n_blocks = (n_px + _BLOCK - 1) // _BLOCK
    sums = np.zeros(n_blocks)
    counts = np.zeros(n_blocks, np.int64)
    for blk in nb.prange(n_blocks):
        lo = blk * _BLOCK
        hi = min(n_px, lo + _BLOCK)
        total = 0.0
        count = 0
        if sel.size == 0:
            for e in range(lo * channels, hi * channels):
                d = np.float64(a[e] - b[e])
                total += d * d
            count = hi - lo
        else:
            for p in range(lo, hi):
                s = 0.0
                for c in range(channels):
                    d = np.float64(a[p * channels + c] - b[p * channels + c])
                    s += d * d
                on = sel[p]
                total += s if on else 0.0
                count += 1 if on else 0
        sums[blk] = total
        counts[blk] = count
    total = 0.0
    count = 0
    for blk in range(n_blocks):
        total += sums[blk]
        count += counts[blk]
    return total, count * channels


def mean_squared_difference(a: np.ndarray, b: np.ndarray,
                            selection: np.ndarray | None = None) -> float:
    """Mean of ``(a - b)**2`` over pixels (and channels), optionally over selected pixels.

    Parameters
    ----------
    a, b : ndarray, float32, shape (H, W) or (H, W, C)
        Images of one shape.
    selection : ndarray of bool, shape (H, W), optional
        Pixels to average over (None = all).

    Returns
    -------
    float
        The mean squared difference (float64 accumulation); NaN when nothing is selected.
    """
    if a.shape != b.shape:
        raise InvalidInput(f"shape mismatch: {a.shape} vs {b.shape}")
    channels = a.shape[2] if a.ndim == 3 else 1
    fa = np.ascontiguousarray(a, np.float32).reshape(-1)
    fb = np.ascontiguousarray(b, np.float32).reshape(-1)
    if selection is None:
        sel = np.zeros(0, np.bool_)
    else:
        if selection.shape != a.shape[:2]:
            raise InvalidInput(f"selection shape {selection.shape} does not match {a.shape[:2]}")
        sel = np.ascontiguousarray(selection, np.bool_).reshape(-1)
    total, count = _sum_sq_diff(fa, fb, sel, channels)
    return float(total / count) if count else float("nan")
