"""UTIA anisotropic BRDF database ``.bin`` files (Filip & Vavra, CGF 33(7), 2014).

Layout (as read by J. Filip's reader and its ports in dj_brdf.h, asztr/UTIA-brdf, A. Fichet's
utia.py): raw little-endian float64, no header, shape ``(3, 6, 48, 6, 48)`` =
``[channel, theta_i, phi_i, theta_v, phi_v]`` (planar R, G, B), theta at 0, 15, ..., 75 deg,
phi at 0, 7.5, ..., 352.5 deg; 248,832 values = 1,990,656 bytes.

Evaluation: quadrilinear interpolation, phi wraps around (index 48 -> 0); for theta > 75 deg the
theta index is clamped to the last interval (60-75 deg), i.e. linear extrapolation as in the
published readers; the result is clamped to >= 0; 0 below the horizon.

Colour and scale: the published readers disagree (raw values; inverse sRGB; ``1/140`` then
inverse sRGB then ``x100``) and no unit is documented. We treat the stored numbers as **linear
RGB ``f_r`` in 1/sr** (``encoding="linear"``, the default; our writer stores exactly that, so
a round trip is exact). ``encoding="srgb"`` applies the inverse sRGB curve per value on reading
(Fichet's convention) for users who want that interpretation. The absolute scale cancels in a
reference-vs-test comparison as long as both sides are read the same way. Negative stored values
(present in some database files) are clamped to 0 and counted in :meth:`describe`.

Missing measurements: the format has no marker for them.  The grid is complete (every
direction pair of the 6 x 48 x 6 x 48 layout was measured; the file size is fixed), NaN and
Inf are rejected, and the negative values are measurement noise around 0 (the published
readers clamp them as we do), not missing samples.  So a UTIA BRDF has no ``missing_samples``
and never leaves a pixel out (README, "Missing measurements").
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..base import BRDF, BRDFError, prepare_angles
from ..isotropy import table_is_isotropic
from .common import MeasuredBRDF, atomic_write_bytes, check_finite, tabulate
from .interp import grid4_kernel

__all__ = ["UTIA_SHAPE", "UTIA_NBYTES", "UTIABRDF", "read_utia", "parse_utia_bytes",
           "read_utia_array", "parse_utia_array", "write_utia", "write_utia_array",
           "utia_axes"]

UTIA_SHAPE = (3, 6, 48, 6, 48)
UTIA_NBYTES = int(np.prod(UTIA_SHAPE)) * 8
STEP_THETA = math.radians(15.0)
STEP_PHI = math.radians(7.5)


def utia_axes() -> tuple[np.ndarray, np.ndarray]:
    """Return the UTIA sample angles ``(theta, phi)`` in radians, shapes (6,) and (48,)."""
    return np.arange(6) * STEP_THETA, np.arange(48) * STEP_PHI


def _label(flat: int) -> str:
    c, ti, pi_, tv, pv = np.unravel_index(flat, UTIA_SHAPE)
    return (f"channel {'RGB'[c]}, theta_i {ti * 15} deg, phi_i {pi_ * 7.5:g} deg, "
            f"theta_v {tv * 15} deg, phi_v {pv * 7.5:g} deg")


def parse_utia_array(data: bytes, filename: str) -> np.ndarray:
    """Validate UTIA file bytes and return the raw values.

    Parameters
    ----------
    data : bytes
        File content.
    filename : str
        Used in error messages.

    Returns
    -------
    numpy.ndarray, shape (3, 6, 48, 6, 48), float64
        Stored values (negative values kept).

    Raises
    ------
    BRDFError
        Wrong size (truncated / oversized) or NaN/Inf values.
    """
    if len(data) != UTIA_NBYTES:
        kind = "truncated" if len(data) < UTIA_NBYTES else "oversized"
        raise BRDFError(f"{filename}: UTIA .bin file {kind}: {len(data)} bytes, expected "
                        f"{UTIA_NBYTES} (3x6x48x6x48 little-endian float64, no header)")
    values = np.frombuffer(data, dtype="<f8").reshape(UTIA_SHAPE)
    check_finite(values, f"{filename}: UTIA .bin values", _label)
    return values.astype(np.float64)


def read_utia_array(path) -> np.ndarray:
    """Read and validate a UTIA ``.bin`` file; see :func:`parse_utia_array`."""
    path = Path(path)
    return parse_utia_array(path.read_bytes(), path.name)


def write_utia_array(path, values: np.ndarray) -> None:
    """Write a ``(3, 6, 48, 6, 48)`` array as a UTIA ``.bin`` file (atomically).

    Raises
    ------
    BRDFError
        Wrong shape or non-finite values.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.shape != UTIA_SHAPE:
        raise BRDFError(f"{Path(path).name}: UTIA data must have shape {UTIA_SHAPE}, "
                        f"got {values.shape}")
    check_finite(values, f"{Path(path).name}: UTIA data to write", _label)
    atomic_write_bytes(path, values.astype("<f8").tobytes())


class UTIABRDF(MeasuredBRDF):
    """A BRDF from a UTIA ``.bin`` file (see the module docstring for the evaluation rules).

    Parameters
    ----------
    values : numpy.ndarray, shape (3, 6, 48, 6, 48)
        Stored values.
    filename : str
    data : bytes
        File bytes (for the digest).
    encoding : {"linear", "srgb"}
        Interpretation of the stored numbers.
    """

    def __init__(self, values: np.ndarray, filename: str, data: bytes, encoding: str = "linear"):
        n_negative = int((values < 0).sum())
        clamped = np.maximum(values, 0.0)
        if encoding == "srgb":
            clamped = np.where(clamped <= 0.04045, clamped / 12.92,
                               ((clamped + 0.055) / 1.055) ** 2.4)
        elif encoding != "linear":
            raise BRDFError(f"{filename}: unknown UTIA encoding {encoding!r} "
                            "(expected 'linear' or 'srgb')")
        super().__init__("utia", filename, data,
                         {"encoding": encoding, "negative_values_clamped": n_negative})
        # (ti, pi, tv, pv, channel) float32: the 3 channels of a corner share a cache line
        self.table = np.ascontiguousarray(np.moveaxis(clamped, 0, -1), dtype=np.float32)
        # both azimuths on one periodic 7.5-degree grid: a joint shift by one node is a turn
        self.isotropic = table_is_isotropic(self.table, (1, 3))
        self.isotropy_basis = "content"

    def evaluate_planar(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        ti, pi_, to, po = prepare_angles(theta_i, phi_i, theta_o, phi_o)
        planar = np.empty((3, ti.shape[0]), dtype=np.float32)
        grid4_kernel(ti, pi_, to, po, self.table, 0.0, STEP_THETA, 0.0, 0.0, STEP_THETA, 0.0,
                     True, planar)
        return planar


def parse_utia_bytes(data: bytes, filename: str, encoding: str = "linear") -> UTIABRDF:
    """Build a :class:`UTIABRDF` from file bytes (validated by :func:`parse_utia_array`)."""
    return UTIABRDF(parse_utia_array(data, filename), filename, data, encoding)


def read_utia(path, encoding: str = "linear") -> UTIABRDF:
    """Read a UTIA ``.bin`` file; see the module docstring."""
    path = Path(path)
    return parse_utia_bytes(path.read_bytes(), path.name, encoding)


def write_utia(path, brdf: BRDF) -> None:
    """Tabulate ``brdf`` at the UTIA sample directions and write a ``.bin`` file atomically.

    The stored value at ``[c, ti, pi, tv, pv]`` is ``brdf.evaluate`` at
    ``(theta_i, phi_i, theta_v, phi_v)`` of those indices (incident = ``_i``, view = ``_o``).
    """
    theta, phi = utia_axes()
    grid = tabulate(brdf, theta, phi, theta, phi)  # (6, 48, 6, 48, 3)
    write_utia_array(path, np.moveaxis(grid, -1, 0).astype(np.float64))
