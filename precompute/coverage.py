"""Direction-space coverage: the onion-slice 4D histogram and the theta_h/theta_d histogram.

Onion-slice parameterization (Havran, Filip, Myszkowski 2010; HFM16 Section 4): for a local
unit vector (x, y, z), ``beta = asin(x)`` and ``alpha = atan2(y, z)``, both in [-90, 90] degrees
on the upper hemisphere.  Each angle falls in one of 13 bins centred on the nodes -90, -75, ...,
90 degrees: ``bin = round((angle + 90) / 15)``.  The 4D histogram over (beta_i, alpha_i, beta_v,
alpha_v) has 13^4 = 28,561 bins; ``coverage_4d`` is the fraction of occupied bins over the lit
pixels (HFM16 Section 4, "proportion of non-empty histogram bins").
"""

from __future__ import annotations

import numpy as np

from .frames import angles_to_local

__all__ = [
    "N_NODES",
    "to_onion",
    "from_onion",
    "onion_bins",
    "onion_histogram",
    "coverage_4d",
    "dark_fraction",
    "half_diff_angles",
    "half_diff_histogram",
]

STEP_DEG = 15.0
N_NODES = int(round(180 / STEP_DEG)) + 1  # 13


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


def onion_bins(angle: np.ndarray) -> np.ndarray:
    """Bin index 0..12 of an onion angle in radians: ``round((deg + 90) / 15)``, clipped."""
    k = np.rint((np.degrees(angle) + 90.0) / STEP_DEG)
    return np.clip(k, 0, N_NODES - 1).astype(np.int64)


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


def half_diff_angles(theta_i, phi_i, theta_v, phi_v) -> tuple[np.ndarray, np.ndarray]:
    """theta_h and theta_d in radians (Rusinkiewicz 1998): half vector and its angle to wi."""
    wi = angles_to_local(theta_i, phi_i)
    wo = angles_to_local(theta_v, phi_v)
    h = wi + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    theta_h = np.arccos(np.clip(h[..., 2], -1.0, 1.0))
    theta_d = np.arccos(np.clip(np.sum(wi * h, -1), -1.0, 1.0))
    return theta_h, theta_d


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
