"""MERL isotropic BRDF ``.binary`` files (Matusik, Pfister, Brand, McMillan, SIGGRAPH 2003).

Layout (MERL ``BRDFRead.cpp``, 2005): a header of 3 little-endian int32 ``dims = (90, 90, 180)``
(theta_half, theta_diff, phi_diff), then ``3 n`` float64 (``n = prod(dims)``): the red block,
the green block, the blue block; as numpy ``data.reshape(3, 90, 90, 180)[c, i_th, i_td, i_pd]``.
Stored values are multiplied by the channel scales ``R 1/1500, G 1.15/1500, B 1.66/1500`` to give
``f_r`` in 1/sr. Negative values mark missing samples (below the horizon at measurement); NaN
and Inf are errors.  A bin is missing when any of its three channels is negative.  Its lookup
evaluates to 0 (``evaluate``, ``evaluate_planar``: the values every consumer, e.g. the blind
spot, reads), and :meth:`MERLBRDF.missing_samples` says which looked-up samples hit a missing
bin: :func:`brdfdiff.engine.compare` leaves those pixels out of every metric and map (README,
"Missing measurements").  A file without negative values has no missing bin and that method
answers None at once.

We also accept ``dims = (90, 90, 360)``: phi_diff over the full ``[0, 2 pi)`` without the
reciprocity folding, for non-reciprocal data (our own extension; bin ``k`` covers
``[k, k+1) * 2 pi / 360``).

Lookup (as the reference reader, nearest bin, no interpolation), with Rusinkiewicz's
half/difference angles (SIGGRAPH/EGWR 1998) computed as in ``std_coords_to_half_diff_coords``:
``i_th = floor(sqrt(theta_h / (pi/2) * 90 * 90))`` (bin ``i`` starts at
``theta_h = (i/90)^2 pi/2``), ``i_td = floor(theta_d / (pi/2) * 90)``, and for 180 bins
``phi_d += pi`` if negative, ``i_pd = floor(phi_d / pi * 180)``; all clamped to the valid range.
The material is isotropic: only ``phi_o - phi_i`` matters.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import prange

from brdfdiff.infra.fastmath import atan2_vec as atan2
from brdfdiff.infra.fastmath import sincos_vec as sincos
from brdfdiff.infra.kernel_cache import kernel

from ..base import BRDF, HALF_PI, BRDFError, prepare_angles
from .common import MeasuredBRDF, atomic_write_bytes, check_finite

__all__ = ["MERL_SCALE", "MERLBRDF", "read_merl", "parse_merl_bytes", "write_merl",
           "merl_expected_size"]

MERL_SCALE = (1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0)
N_THETA_H = 90
N_THETA_D = 90
SUPPORTED_DIMS = ((90, 90, 180), (90, 90, 360))


def merl_expected_size(dims) -> int:
    """File size in bytes of a MERL file with header ``dims``."""
    return 12 + 3 * 8 * int(np.prod(dims))


BLOCK = 1024


@kernel(fastmath=True, error_model="numpy")
def _merl_bins(theta_i, phi_i, theta_o, phi_o, start, stop, n_phi_d, bins):
    """Table row of each direction pair in ``[start, stop)`` (-1 below the horizon).

    The half/difference angles here are the reader's own (MERL's rotation convention for
    phi_d, with the vectorisable ``atan2_vec``/``sincos_vec``), not
    :func:`brdfdiff.precompute.frames.half_diff_xyz`: the bins must follow the published
    reader's arithmetic, and that one has no phi_d.

    Kept free of memory gathers so that LLVM vectorises it (measured: 5x faster than a loop
    that also gathers the table values).
    """
    full_circle = n_phi_d == 360
    phi_scale = n_phi_d / (2.0 * math.pi) if full_circle else n_phi_d / math.pi
    phi_shift = 2.0 * math.pi if full_circle else math.pi
    for k in range(start, stop):
        ti = theta_i[k]
        to = theta_o[k]
        valid = ti < HALF_PI and to < HALF_PI
        sti, cti = sincos(ti)
        spi, cpi = sincos(phi_i[k])
        sto, cto = sincos(to)
        spo, cpo = sincos(phi_o[k])
        ix = sti * cpi
        iy = sti * spi
        iz = cti
        hx = ix + sto * cpo
        hy = iy + sto * spo
        hz = iz + cto
        inv = 1.0 / max(math.sqrt(hx * hx + hy * hy + hz * hz), 1e-30)
        hx *= inv
        hy *= inv
        hz *= inv
        sin_th = math.sqrt(hx * hx + hy * hy)
        theta_h = atan2(sin_th, hz)
        inv_s = 1.0 / max(sin_th, 1e-12)
        cph = hx * inv_s if sin_th > 1e-12 else 1.0
        sph = hy * inv_s if sin_th > 1e-12 else 0.0
        # diff = Ry(-theta_h) Rz(-phi_h) omega_i
        rx = cph * ix + sph * iy
        ry = -sph * ix + cph * iy
        dx = hz * rx - sin_th * iz
        dz = sin_th * rx + hz * iz
        dy = ry
        theta_d = atan2(math.sqrt(dx * dx + dy * dy), dz)
        phi_d = atan2(dy, dx)
        phi_d += phi_shift if phi_d < 0.0 else 0.0
        i_th = min(max(math.floor(math.sqrt(max(theta_h, 0.0) / HALF_PI * 8100.0)), 0.0), 89.0)
        i_td = min(max(math.floor(theta_d / HALF_PI * 90.0), 0.0), 89.0)
        i_pd = min(max(math.floor(phi_d * phi_scale), 0.0), n_phi_d - 1.0)
        row = (i_th * 90.0 + i_td) * n_phi_d + i_pd
        bins[k - start] = np.int32(row) if valid else np.int32(-1)


@kernel(parallel=True, fastmath=True, error_model="numpy")
def _merl_kernel(theta_i, phi_i, theta_o, phi_o, table, n_phi_d, out):
    """Nearest-bin MERL lookup; ``table`` has shape (90 * 90 * n_phi_d, 3) float32,
    ``out`` shape (3, N) float32."""
    n = theta_i.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    for b in prange(n_blocks):
        start = b * BLOCK
        stop = min(start + BLOCK, n)
        bins = np.empty(BLOCK, dtype=np.int32)
        _merl_bins(theta_i, phi_i, theta_o, phi_o, start, stop, n_phi_d, bins)
        for k in range(start, stop):
            row = bins[k - start]
            if row >= 0:
                out[0, k] = table[row, 0]
                out[1, k] = table[row, 1]
                out[2, k] = table[row, 2]
            else:
                out[0, k] = 0.0
                out[1, k] = 0.0
                out[2, k] = 0.0


class MERLBRDF(MeasuredBRDF):
    """An isotropic BRDF from a MERL ``.binary`` file (see the module docstring).

    Parameters
    ----------
    raw : numpy.ndarray, shape (3, 90, 90, n_phi_d), float64
        Stored (unscaled) values; negative = missing.
    filename : str
    data : bytes
        File bytes (for the digest).
    """

    def __init__(self, raw: np.ndarray, filename: str, data: bytes):
        negative = raw < 0
        n_missing = int(negative.sum())
        super().__init__("merl", filename, data,
                         {"dims": list(raw.shape[1:]), "missing_samples": n_missing})
        self.n_phi_d = raw.shape[3]
        scale = np.asarray(MERL_SCALE).reshape(3, 1, 1, 1)
        scaled = np.where(negative, 0.0, raw * scale)
        self.table = np.ascontiguousarray(scaled.reshape(3, -1).T, dtype=np.float32)
        # per table row: True where any channel is missing; None when no bin is (the common
        # case: missing_samples then costs nothing)
        self.missing_bins = negative.reshape(3, -1).any(axis=0) if n_missing else None
        self.missing_bin_count = 0 if self.missing_bins is None else int(self.missing_bins.sum())
        self.isotropic = True  # the format stores (theta_h, theta_d, phi_d) only
        self.isotropy_basis = "format"

    def evaluate_planar(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        ti, pi_, to, po = prepare_angles(theta_i, phi_i, theta_o, phi_o)
        planar = np.empty((3, ti.shape[0]), dtype=np.float32)
        _merl_kernel(ti, pi_, to, po, self.table, self.n_phi_d, planar)
        return planar

    def missing_samples(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray | None:
        """Which direction pairs look up a missing bin (their value reads 0).

        The same bins as :meth:`evaluate_planar` (the reader's kernel ``_merl_bins``, one
        pass over the directions); pairs below the horizon are not missing (0 by definition).

        Parameters
        ----------
        theta_i, phi_i, theta_o, phi_o : array_like, shape (N,)
            Local angles, radians.

        Returns
        -------
        numpy.ndarray of bool, shape (N,), or None
            True where the lookup hits a missing bin; None when the file has no missing bin
            (nothing is computed then).
        """
        if self.missing_bins is None:
            return None
        ti, pi_, to, po = prepare_angles(theta_i, phi_i, theta_o, phi_o)
        n = ti.shape[0]
        bins = np.empty(n, dtype=np.int32)
        if n:
            _merl_bins(ti, pi_, to, po, 0, n, self.n_phi_d, bins)
        return self.missing_bins[np.maximum(bins, 0)] & (bins >= 0)


def parse_merl_bytes(data: bytes, filename: str) -> MERLBRDF:
    """Validate MERL file bytes and build a :class:`MERLBRDF`.

    Raises
    ------
    BRDFError
        Header dims unsupported, file truncated or oversized, NaN/Inf values.
    """
    if len(data) < 12:
        raise BRDFError(f"{filename}: MERL file truncated: {len(data)} bytes, shorter than the "
                        "12-byte header")
    dims = tuple(int(v) for v in np.frombuffer(data[:12], dtype="<i4"))
    if dims not in SUPPORTED_DIMS:
        raise BRDFError(f"{filename}: MERL header dims {dims} not supported (expected "
                        "(90, 90, 180), or (90, 90, 360) for non-reciprocal data)")
    expected = merl_expected_size(dims)
    if len(data) != expected:
        kind = "truncated" if len(data) < expected else "oversized"
        raise BRDFError(f"{filename}: MERL file {kind}: {len(data)} bytes, expected {expected} "
                        f"for dims {dims} (12-byte header + 3 x {int(np.prod(dims))} float64)")
    raw = np.frombuffer(data, dtype="<f8", offset=12).reshape((3,) + dims)

    def label(flat):
        c, th, td, pd = np.unravel_index(flat, raw.shape)
        return (f"{('red', 'green', 'blue')[c]} block, theta_half index {th}, "
                f"theta_diff index {td}, phi_diff index {pd}")

    check_finite(raw, f"{filename}: MERL values", label)
    return MERLBRDF(raw, filename, data)


def read_merl(path) -> MERLBRDF:
    """Read a MERL ``.binary`` file; see the module docstring."""
    path = Path(path)
    return parse_merl_bytes(path.read_bytes(), path.name)


def _half_diff_to_io(theta_h, theta_d, phi_d):
    """Directions (theta_i, phi_i, theta_o, phi_o) for half/difference angles with phi_h = 0.

    Inverse of the lookup mapping: ``omega_i = Ry(theta_h) d``, ``omega_o = 2 (omega_i.h) h -
    omega_i`` with ``h = Ry(theta_h) z`` (Rusinkiewicz 1998; dj_brdf ``hd_to_io``).
    """
    dx = np.sin(theta_d) * np.cos(phi_d)
    dy = np.sin(theta_d) * np.sin(phi_d)
    dz = np.cos(theta_d)
    ch, sh = np.cos(theta_h), np.sin(theta_h)
    ix = ch * dx + sh * dz
    iy = dy
    iz = -sh * dx + ch * dz
    hx, hz = sh, ch
    dot = ix * hx + iz * hz
    ox = 2 * dot * hx - ix
    oy = -iy
    oz = 2 * dot * hz - iz
    theta_i = np.arccos(np.clip(iz, -1, 1))
    theta_o = np.arccos(np.clip(oz, -1, 1))
    return theta_i, np.arctan2(iy, ix), theta_o, np.arctan2(oy, ox)


def write_merl(path, brdf: BRDF, n_phi_d: int = 180) -> None:
    """Tabulate ``brdf`` at the MERL bin centres and write a ``.binary`` file atomically.

    Each bin is sampled at its centre in index space (``theta_h = ((i + 0.5)/90)^2 pi/2``,
    ``theta_d = (j + 0.5)/90 * pi/2``, ``phi_d = (k + 0.5) * pi/180`` (or ``2 pi/360``)), so that
    the nearest-bin lookup returns the centre value. Bins whose directions fall below the
    horizon are stored as -1 (missing).

    Parameters
    ----------
    path : str or Path
    brdf : BRDF
        Should be isotropic (only ``phi_o - phi_i`` may matter); evaluated with ``phi_h = 0``.
    n_phi_d : {180, 360}
    """
    if n_phi_d not in (180, 360):
        raise BRDFError(f"{Path(path).name}: n_phi_d must be 180 or 360, got {n_phi_d}")
    span = math.pi if n_phi_d == 180 else 2 * math.pi
    th = ((np.arange(N_THETA_H) + 0.5) / N_THETA_H) ** 2 * HALF_PI
    td = (np.arange(N_THETA_D) + 0.5) / N_THETA_D * HALF_PI
    pd = (np.arange(n_phi_d) + 0.5) / n_phi_d * span
    g_th, g_td, g_pd = (g.ravel() for g in np.meshgrid(th, td, pd, indexing="ij"))
    ti, pi_, to, po = _half_diff_to_io(g_th, g_td, g_pd)
    values = brdf.evaluate(ti, pi_, to, po).astype(np.float64)  # (n, 3)
    values /= np.asarray(MERL_SCALE)
    below = (ti >= HALF_PI) | (to >= HALF_PI)
    values[below] = -1.0
    header = np.array([N_THETA_H, N_THETA_D, n_phi_d], dtype="<i4").tobytes()
    atomic_write_bytes(path, header + np.ascontiguousarray(values.T).astype("<f8").tobytes())
