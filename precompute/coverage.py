"""Direction-space coverage: the onion-slice 4D histogram and the theta_h/theta_d histogram.

Onion-slice parameterization (Havran, Filip, Myszkowski 2010; HFM16 Section 4): for a local
unit vector (x, y, z), ``beta = asin(x)`` and ``alpha = atan2(y, z)``, both in [-90, 90] degrees
on the upper hemisphere.  Each angle falls in one of 13 bins centred on the nodes -90, -75, ...,
90 degrees: ``bin = floor((angle + 90) / 15 + 1/2)``, the nearest node with a tie going up
(:func:`onion_index`, the one rule).  The 4D histogram over (beta_i, alpha_i, beta_v,
alpha_v) has 13^4 = 28,561 bins; ``coverage_4d`` is the fraction of occupied bins over the lit
pixels (HFM16 Section 4, "proportion of non-empty histogram bins").

The isotropic domain
--------------------
An isotropic BRDF depends on (theta_i, theta_o, |phi_i - phi_o|) only, and by reciprocity it
is symmetric in i and o.  Its cells: theta_i and theta_o each in 13 equal bins of [0, 90]
degrees and |delta phi| (wrapped to [0, 180]) in 13 equal bins of [0, 180] degrees,
``bin = min(floor(angle / width), 12)``; the pair is folded so that the first theta bin is the
smaller (``lo = min(b_i, b_o)``, ``hi = max(b_i, b_o)``).  That leaves 13 * 14 / 2 * 13 = 1,183
reachable cells of the (13, 13, 13) ``iso_histogram`` indexed ``[lo, hi, delta phi]`` (cells
with lo > hi stay empty); ``coverage_iso`` is the fraction of the 1,183 cells holding a lit
pixel.  A 4D cell the surface does not see hides nothing from an isotropic BRDF when a
rotation of it about the normal is seen, which is why the two coverages differ.
"""

from __future__ import annotations

import math

import numpy as np

from brdfdiff.infra.fastmath import atan2_fast
from brdfdiff.infra.kernel_cache import kernel

from .frames import angles_to_local, half_diff_angles

__all__ = [
    "N_NODES",
    "to_onion",
    "from_onion",
    "onion_bins",
    "onion_index",
    "onion_bins_xyz",
    "onion_histogram",
    "coverage_4d",
    "dark_fraction",
    "half_diff_angles",
    "half_diff_histogram",
    "N_ISO_BINS",
    "N_ISO_CELLS",
    "iso_bins",
    "iso_histogram",
    "lit_iso_histogram",
    "coverage_iso",
    "unfold_onion",
    "unfold_iso",
]

STEP_DEG = 15.0
N_NODES = int(round(180 / STEP_DEG)) + 1  # 13

#: Bins per axis of the isotropic domain (theta_i, theta_o over [0, 90], |dphi| over [0, 180]).
N_ISO_BINS = 13
#: Reachable cells of the isotropic domain, folded by reciprocity: 13 * 14 / 2 * 13.
N_ISO_CELLS = N_ISO_BINS * (N_ISO_BINS + 1) // 2 * N_ISO_BINS  # 1183


def to_onion(theta: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(alpha, beta) in radians from spherical (theta, phi) in radians.

    ``beta = asin(x)``, ``alpha = atan2(y, z)`` with ``(x, y, z)`` the local unit vector.
    """
    v = angles_to_local(theta, phi)
    beta = np.arcsin(np.clip(v[..., 0], -1.0, 1.0))
    alpha = np.arctan2(v[..., 1], v[..., 2])
    return alpha, beta


def from_onion(alpha: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`to_onion`: (theta, phi) in radians, phi in [0, 2 pi)."""
    x = np.sin(beta)
    y = np.sin(alpha) * np.cos(beta)
    z = np.cos(alpha) * np.cos(beta)
    theta = np.arccos(np.clip(z, -1.0, 1.0))
    phi = np.mod(np.arctan2(y, x), 2 * np.pi)
    return theta, phi


@kernel(inline="always")
def onion_index(degrees):
    """Bin index 0..12 of an onion angle in degrees: the nearest node of -90, -75, ..., 90,
    ``floor((deg + 90) / 15 + 1/2)`` (a tie goes to the upper node), clipped.  The one binning
    rule of the renderer's per-pixel bins and of :func:`onion_bins`."""
    return min(max(int(math.floor((degrees + 90.0) / STEP_DEG + 0.5)), 0), N_NODES - 1)


@kernel(inline="always")
def onion_bins_xyz(x, y, z):
    """Onion-slice bins (beta, alpha) of a local unit vector (x, y, z): ``beta = asin(x)``,
    ``alpha = atan2(y, z)``, each by :func:`onion_index`."""
    beta = math.degrees(atan2_fast(x, math.sqrt(y * y + z * z)))  # = asin(x), unit vector
    alpha = math.degrees(atan2_fast(y, z))
    return onion_index(beta), onion_index(alpha)


@kernel
def _onion_index_loop(degrees, out):
    for k in range(degrees.shape[0]):
        out[k] = onion_index(degrees[k])


def onion_bins(angle: np.ndarray) -> np.ndarray:
    """Bin index 0..12 (int64, the shape of ``angle``) of onion angles in radians, by
    :func:`onion_index`."""
    deg = np.ascontiguousarray(np.degrees(np.asarray(angle, np.float64)))
    out = np.empty(deg.size, np.int64)
    _onion_index_loop(deg.reshape(-1), out)
    return out.reshape(deg.shape)


def _flat_bins(theta_i, phi_i, theta_v, phi_v):
    a_i, b_i = to_onion(theta_i, phi_i)
    a_v, b_v = to_onion(theta_v, phi_v)
    n = N_NODES
    return ((onion_bins(b_i) * n + onion_bins(a_i)) * n + onion_bins(b_v)) * n + onion_bins(a_v)


def onion_histogram(theta_i, phi_i, theta_v, phi_v) -> np.ndarray:
    """Counts of the 4D onion-slice histogram.

    Parameters
    ----------
    theta_i, phi_i, theta_v, phi_v : ndarray of shape (N,)
        Angles (radians) of the lit samples.

    Returns
    -------
    ndarray of shape (13, 13, 13, 13), int64
        Indexed ``[beta_i, alpha_i, beta_v, alpha_v]``.
    """
    flat = _flat_bins(theta_i, phi_i, theta_v, phi_v)
    return np.bincount(flat, minlength=N_NODES**4).reshape((N_NODES,) * 4)


def coverage_4d(theta_i, phi_i, theta_v, phi_v) -> float:
    """Fraction (0..1) of the 28,561 onion-slice bins holding at least one sample."""
    if np.size(theta_i) == 0:
        return 0.0
    flat = _flat_bins(theta_i, phi_i, theta_v, phi_v)
    return float(np.unique(flat).size) / N_NODES**4


def dark_fraction(mask: np.ndarray) -> float:
    """Non-lit surface pixels over surface pixels (mask 2 or 3 over mask >= 1)."""
    surface = int(np.count_nonzero(mask))
    if surface == 0:
        return 1.0
    return float(np.count_nonzero(mask >= 2)) / surface


def half_diff_histogram(theta_i, phi_i, theta_v, phi_v, bins: int = 90) -> np.ndarray:
    """2D histogram (bins x bins) of (theta_h, theta_d) over [0, 90] degrees, as HFM16 Fig. 14.

    Returns
    -------
    ndarray of shape (bins, bins), int64
        Indexed ``[theta_h bin, theta_d bin]``.
    """
    th, td = half_diff_angles(theta_i, phi_i, theta_v, phi_v)
    hist, _, _ = np.histogram2d(
        np.degrees(th), np.degrees(td), bins=bins, range=[[0, 90], [0, 90]]
    )
    return hist.astype(np.int64)


def iso_bins(theta_i, phi_i, theta_v, phi_v) -> np.ndarray:
    """Flat index of each sample's isotropic cell in the (13, 13, 13) ``iso_histogram``.

    Parameters
    ----------
    theta_i, phi_i, theta_v, phi_v : ndarray of shape (N,)
        Local angles (radians): polar angles in [0, pi/2], azimuths any.

    Returns
    -------
    ndarray of shape (N,), int64
        ``(lo * 13 + hi) * 13 + dphi`` with ``lo <= hi`` the sorted theta bins (the module
        docstring gives the rule).
    """
    n = N_ISO_BINS
    theta_width = (np.pi / 2) / n
    bi = np.minimum((np.asarray(theta_i, np.float64) / theta_width).astype(np.int64), n - 1)
    bo = np.minimum((np.asarray(theta_v, np.float64) / theta_width).astype(np.int64), n - 1)
    d = np.abs(np.asarray(phi_i, np.float64) - np.asarray(phi_v, np.float64)) % (2 * np.pi)
    d = np.minimum(d, 2 * np.pi - d)  # |delta phi| in [0, pi]
    bd = np.minimum((d / (np.pi / n)).astype(np.int64), n - 1)
    lo = np.minimum(bi, bo)
    hi = np.maximum(bi, bo)
    return (np.maximum(lo, 0) * n + hi) * n + np.maximum(bd, 0)


def iso_histogram(theta_i, phi_i, theta_v, phi_v) -> np.ndarray:
    """Counts of the samples in the cells of the isotropic domain.

    Returns
    -------
    ndarray of shape (13, 13, 13), int64
        Indexed ``[theta_lo bin, theta_hi bin, |delta phi| bin]``; zero where lo > hi.
    """
    flat = iso_bins(theta_i, phi_i, theta_v, phi_v)
    return np.bincount(flat, minlength=N_ISO_BINS**3).reshape((N_ISO_BINS,) * 3)


def coverage_iso(theta_i, phi_i, theta_v, phi_v) -> float:
    """Fraction (0..1) of the 1,183 reachable isotropic cells holding at least one sample."""
    if np.size(theta_i) == 0:
        return 0.0
    return float(np.unique(iso_bins(theta_i, phi_i, theta_v, phi_v)).size) / N_ISO_CELLS


@kernel
def _lit_iso_counts(theta_i, phi_i, theta_v, phi_v, mask, counts):
    # the arithmetic of iso_bins, in the same order (IEEE float64, truncation of non-negative
    # quotients), so the counts equal iso_histogram's exactly; one pass, no temporaries
    n = N_ISO_BINS
    theta_width = (np.pi / 2) / n
    dphi_width = np.pi / n
    two_pi = 2 * np.pi
    h, w = mask.shape
    for r in range(h):
        for c in range(w):
            if mask[r, c] != 1:
                continue
            bi = min(int(np.float64(theta_i[r, c]) / theta_width), n - 1)
            bo = min(int(np.float64(theta_v[r, c]) / theta_width), n - 1)
            d = abs(np.float64(phi_i[r, c]) - np.float64(phi_v[r, c]))
            if d >= two_pi:  # stored azimuths lie in [0, 2 pi): d % 2 pi is d itself
                d = d % two_pi
            d = min(d, two_pi - d)
            bd = min(int(d / dphi_width), n - 1)
            lo = max(min(bi, bo), 0)
            hi = max(bi, bo)
            counts[(lo * n + hi) * n + max(bd, 0)] += 1


def lit_iso_histogram(theta_i, phi_i, theta_v, phi_v, mask) -> np.ndarray:
    """:func:`iso_histogram` of the lit pixels (``mask == 1``) of (H, W) angle arrays, in one
    compiled pass (the table builder's path; equal to the numpy reference exactly).

    Returns
    -------
    ndarray of shape (13, 13, 13), int64
    """
    counts = np.zeros(N_ISO_BINS**3, np.int64)
    _lit_iso_counts(np.ascontiguousarray(theta_i), np.ascontiguousarray(phi_i),
                    np.ascontiguousarray(theta_v), np.ascontiguousarray(phi_v),
                    np.ascontiguousarray(mask), counts)
    return counts.reshape((N_ISO_BINS,) * 3)


def unfold_onion(hist: np.ndarray) -> np.ndarray:
    """Unfold the 4D histogram [beta_i, alpha_i, beta_v, alpha_v] into a 2D image.

    The outer 13 x 13 grid of blocks is (alpha_i rows, beta_i columns); each block holds the
    13 x 13 counts over (alpha_v rows, beta_v columns), as in HFM16 Fig. 10.

    Returns
    -------
    ndarray of shape (169, 169)
    """
    n = N_NODES
    # axes: bi, ai, bv, av -> rows (ai, av), cols (bi, bv)
    return hist.transpose(1, 3, 0, 2).reshape(n * n, n * n)


def unfold_iso(hist: np.ndarray) -> np.ndarray:
    """Unfold the isotropic histogram [theta_lo, theta_hi, dphi] into a 2D image.

    Rows are theta_lo (0..90 degrees); the columns are 13 blocks of |phi_i - phi_o|
    (0..180 degrees), each holding the 13 theta_hi bins (0..90 degrees).

    Returns
    -------
    ndarray of shape (13, 169)
    """
    n = hist.shape[0]
    return np.transpose(hist, (0, 2, 1)).reshape(n, n * n)
