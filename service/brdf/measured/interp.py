"""numba kernel for multilinear interpolation on a regular 4-D angle grid with azimuth wrap.

Used by the UTIA reader and the brdfdiff HDF5 grid reader. No I/O.
"""

from __future__ import annotations

import math

from numba import njit, prange

from ..base import HALF_PI

TWO_PI = 2.0 * math.pi


@njit(fastmath=True, cache=True, inline="always", error_model="numpy")
def _theta_coord(theta, t0, dt, n, extrapolate):
    """Lower index and weight along a theta axis ``t0 + k dt, k < n``.

    ``extrapolate``: outside the axis the first/last interval is extended linearly (the UTIA
    readers' behaviour); otherwise the coordinate is clamped to the end samples.
    """
    t = (theta - t0) / dt
    if not extrapolate:
        t = min(max(t, 0.0), n - 1.0)
    i0 = min(max(math.floor(t), 0.0), n - 2.0)
    return int(i0), t - i0


@njit(fastmath=True, cache=True, inline="always", error_model="numpy")
def _phi_coord(phi, p0, n):
    """Lower index, upper index and weight along a periodic phi axis ``p0 + k 2pi/n``."""
    p = (phi - p0) * (n / TWO_PI)
    p = p - n * math.floor(p / n)
    j0 = int(math.floor(p))
    w = p - j0
    if j0 >= n:  # p == n after rounding
        j0 = 0
    j1 = j0 + 1
    if j1 >= n:
        j1 = 0
    return j0, j1, w


@njit(parallel=True, fastmath=True, cache=True, error_model="numpy")
def grid4_kernel(theta_i, phi_i, theta_o, phi_o, table, t0_i, dt_i, p0_i, t0_o, dt_o, p0_o,
                 extrapolate, out):
    """Quadrilinear interpolation of ``table`` at N direction pairs.

    Parameters
    ----------
    theta_i, phi_i, theta_o, phi_o : ndarray, shape (N,)
        Angles in radians.
    table : ndarray, shape (n_ti, n_pi, n_to, n_po, 3), float32
        Values at ``theta = t0 + k dt`` and ``phi = p0 + k 2 pi / n_p``.
    t0_i, dt_i, p0_i, t0_o, dt_o, p0_o : float
        Axis origins and theta steps (radians).
    extrapolate : bool
        Theta outside the axis: linear extrapolation from the end interval (True) or clamping.
    out : ndarray, shape (3, N), float32
        Receives the interpolated values, clamped to >= 0, 0 below the horizon.
    """
    n_ti, n_pi, n_to, n_po = table.shape[0], table.shape[1], table.shape[2], table.shape[3]
    for k in prange(theta_i.shape[0]):
        ti = theta_i[k]
        to = theta_o[k]
        if not (ti < HALF_PI and to < HALF_PI):
            out[0, k] = 0.0
            out[1, k] = 0.0
            out[2, k] = 0.0
            continue
        a0, wa = _theta_coord(ti, t0_i, dt_i, n_ti, extrapolate)
        b0, b1, wb = _phi_coord(phi_i[k], p0_i, n_pi)
        c0, wc = _theta_coord(to, t0_o, dt_o, n_to, extrapolate)
        d0, d1, wd = _phi_coord(phi_o[k], p0_o, n_po)
        r = 0.0
        g = 0.0
        b = 0.0
        for ia in range(2):
            fa = wa if ia else 1.0 - wa
            aa = a0 + ia
            for ib in range(2):
                fb = fa * (wb if ib else 1.0 - wb)
                bb = b1 if ib else b0
                for ic in range(2):
                    fc = fb * (wc if ic else 1.0 - wc)
                    cc = c0 + ic
                    for idd in range(2):
                        f = fc * (wd if idd else 1.0 - wd)
                        dd = d1 if idd else d0
                        r += f * table[aa, bb, cc, dd, 0]
                        g += f * table[aa, bb, cc, dd, 1]
                        b += f * table[aa, bb, cc, dd, 2]
        out[0, k] = max(r, 0.0)
        out[1, k] = max(g, 0.0)
        out[2, k] = max(b, 0.0)
