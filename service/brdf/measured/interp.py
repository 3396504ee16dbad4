"""numba kernel for multilinear interpolation on a regular 4-D angle grid with azimuth wrap.

Used by the UTIA reader and the brdfdiff HDF5 grid reader. No I/O.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from brdfdiff.infra.kernel_cache import kernel

from ..base import HALF_PI

TWO_PI = 2.0 * math.pi


@kernel(fastmath=True, inline="always", error_model="numpy")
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


@kernel(fastmath=True, inline="always", error_model="numpy")
def _phi_coord(phi, p0, n):
    """Lower index, upper index and weight along a periodic phi axis ``p0 + k 2pi/n``."""
    p = (phi - p0) * (n / TWO_PI)
    p = p - n * math.floor(p / n)
    j0 = int(math.floor(p))
    w = p - j0
    # p may land a rounding error outside [0, n): bring the index back into range
    j0 = j0 + n if j0 < 0 else j0
    j0 = j0 - n if j0 >= n else j0
    j1 = j0 + 1
    if j1 >= n:
        j1 = 0
    return j0, j1, w


BLOCK = 1024


@kernel(fastmath=True, inline="always", error_model="numpy")
def _corner4(flat, base, o0, o1, o2, o3, v0, v1, v2, v3):
    """RGB bilinear combination of the 4 outgoing-direction corners at one incident corner."""
    one = np.uint64(1)
    two = np.uint64(2)
    r = (v0 * flat[base + o0] + v1 * flat[base + o1] + v2 * flat[base + o2]
         + v3 * flat[base + o3])
    g = (v0 * flat[base + o0 + one] + v1 * flat[base + o1 + one] + v2 * flat[base + o2 + one]
         + v3 * flat[base + o3 + one])
    b = (v0 * flat[base + o0 + two] + v1 * flat[base + o1 + two] + v2 * flat[base + o2 + two]
         + v3 * flat[base + o3 + two])
    return r, g, b


@kernel(fastmath=True, error_model="numpy")
def _grid4_coords(theta_i, phi_i, theta_o, phi_o, start, stop, n_ti, n_pi, n_to, n_po,
                  t0_i, dt_i, p0_i, t0_o, dt_o, p0_o, extrapolate, idx, wts):
    """Lower/upper indices (idx, (6, BLOCK) int32: a0, b0, b1, c0, d0, d1) and weights
    (wts, (5, BLOCK): wa, wb, wc, wd, valid) for samples ``[start, stop)``; gather-free so that
    it vectorises."""
    for k in range(start, stop):
        j = k - start
        ti = theta_i[k]
        to = theta_o[k]
        a0, wa = _theta_coord(ti, t0_i, dt_i, n_ti, extrapolate)
        b0, b1, wb = _phi_coord(phi_i[k], p0_i, n_pi)
        c0, wc = _theta_coord(to, t0_o, dt_o, n_to, extrapolate)
        d0, d1, wd = _phi_coord(phi_o[k], p0_o, n_po)
        idx[0, j] = a0
        idx[1, j] = b0
        idx[2, j] = b1
        idx[3, j] = c0
        idx[4, j] = d0
        idx[5, j] = d1
        wts[0, j] = wa
        wts[1, j] = wb
        wts[2, j] = wc
        wts[3, j] = wd
        wts[4, j] = 1.0 if (ti < HALF_PI and to < HALF_PI) else 0.0


@kernel(parallel=True, fastmath=True, error_model="numpy")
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
    flat = table.reshape(-1)
    s_a = np.uint64(n_pi * n_to * n_po * 3)  # element strides of the four axes
    s_b = np.uint64(n_to * n_po * 3)
    s_c = np.uint64(n_po * 3)
    s_d = np.uint64(3)
    n = theta_i.shape[0]
    for blk in prange((n + BLOCK - 1) // BLOCK):
        start = blk * BLOCK
        stop = min(start + BLOCK, n)
        idx = np.empty((6, BLOCK), dtype=np.int32)
        wts = np.empty((5, BLOCK), dtype=np.float64)
        _grid4_coords(theta_i, phi_i, theta_o, phi_o, start, stop, n_ti, n_pi, n_to, n_po,
                      t0_i, dt_i, p0_i, t0_o, dt_o, p0_o, extrapolate, idx, wts)
        for k in range(start, stop):
            j = k - start
            a0 = np.uint64(idx[0, j])
            wa = wts[0, j]
            wb = wts[1, j]
            wc = wts[2, j]
            wd = wts[3, j]
            i00 = a0 * s_a + np.uint64(idx[1, j]) * s_b
            i01 = a0 * s_a + np.uint64(idx[2, j]) * s_b
            c0 = np.uint64(idx[3, j]) * s_c
            o0 = c0 + np.uint64(idx[4, j]) * s_d
            o1 = c0 + np.uint64(idx[5, j]) * s_d
            o2 = o0 + s_c
            o3 = o1 + s_c
            v0 = (1.0 - wc) * (1.0 - wd)
            v1 = (1.0 - wc) * wd
            v2 = wc * (1.0 - wd)
            v3 = wc * wd
            r0, g0, b0 = _corner4(flat, i00, o0, o1, o2, o3, v0, v1, v2, v3)
            r1, g1, b1 = _corner4(flat, i01, o0, o1, o2, o3, v0, v1, v2, v3)
            r2, g2, b2 = _corner4(flat, i00 + s_a, o0, o1, o2, o3, v0, v1, v2, v3)
            r3, g3, b3 = _corner4(flat, i01 + s_a, o0, o1, o2, o3, v0, v1, v2, v3)
            u0 = (1.0 - wa) * (1.0 - wb)
            u1 = (1.0 - wa) * wb
            u2 = wa * (1.0 - wb)
            u3 = wa * wb
            valid = wts[4, j]
            out[0, k] = valid * max(u0 * r0 + u1 * r1 + u2 * r2 + u3 * r3, 0.0)
            out[1, k] = valid * max(u0 * g0 + u1 * g1 + u2 * g2 + u3 * g3, 0.0)
            out[2, k] = valid * max(u0 * b0 + u1 * b1 + u2 * b2 + u3 * b3, 0.0)
