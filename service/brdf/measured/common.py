"""Shared pieces of the measured-BRDF readers and writers: base class, atomic writes, checks."""

from __future__ import annotations

import json
import os

import numpy as np

from brdfdiff.infra import atomic
from brdfdiff.reprs import clip

from ..base import BRDF, BRDFError, sha256_hex

__all__ = ["MeasuredBRDF", "atomic_write_bytes", "atomic_writer", "check_finite", "tabulate"]


class MeasuredBRDF(BRDF):
    """Base class of BRDFs read from a file.

    Parameters
    ----------
    format : str
        Format key (``"merl"``, ``"utia"``, ``"rgl"``, ``"brdfdiff-grid"``).
    filename : str
        File name the data came from (base name only is recorded).
    data : bytes
        The file's bytes (only their SHA-256 digest and length are kept).
    extra : dict, optional
        Additional reproducibility facts (e.g. number of missing samples).
    """

    def __init__(self, format: str, filename: str, data: bytes, extra: dict | None = None):
        self.format = format
        self.filename = os.path.basename(str(filename))
        self.name = self.filename
        self.sha256 = sha256_hex(data)
        self.size_bytes = len(data)
        self.extra = dict(extra or {})

    def describe(self) -> dict:
        """Return ``{"type": "measured", "format", "file", "sha256", "size_bytes", ...}``."""
        record = {"type": "measured", "format": self.format, "file": self.filename,
                  "sha256": self.sha256, "size_bytes": self.size_bytes}
        record.update(self.extra)
        return record

    def __repr__(self) -> str:
        """``<ClassName format file NAME, SIZE, sha256 PREFIX…>`` (one line)."""
        size = (f"{self.size_bytes / 1e6:.1f} MB" if self.size_bytes >= 100_000 else
                f"{self.size_bytes:,} bytes")
        return clip(f"<{type(self).__name__} {self.format} file {self.filename}, {size}, "
                    f"sha256 {self.sha256[:12]}…>", 200)

    def cache_key(self) -> tuple:
        """``("measured", format, sha256, extra)``: the file bytes and the reading options (e.g.
        UTIA's encoding) fix the values."""
        return ("measured", self.format, self.sha256, json.dumps(self.extra, sort_keys=True,
                                                                 default=str))


def atomic_writer(path):
    """Context manager giving a temporary path next to ``path``; renamed onto it on success
    (:func:`brdfdiff.infra.atomic.atomic_path`); on error ``path`` is left untouched."""
    return atomic.atomic_path(path)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same directory, then
    :func:`os.replace`)."""
    atomic.write_bytes_atomic(path, data)


def check_finite(values: np.ndarray, where: str, labels=None) -> None:
    """Raise :class:`BRDFError` if ``values`` holds NaN or Inf.

    Parameters
    ----------
    values : numpy.ndarray
        Any shape.
    where : str
        Message prefix naming the file and field.
    labels : callable, optional
        Maps a flat index to a human-readable position.
    """
    bad = ~np.isfinite(values)
    if bad.any():
        flat = int(np.flatnonzero(bad.ravel())[0])
        pos = labels(flat) if labels else f"flat index {flat}"
        n_nan = int(np.isnan(values).sum())
        raise BRDFError(f"{where}: {int(bad.sum())} non-finite values ({n_nan} NaN, "
                        f"{int(bad.sum()) - n_nan} Inf), first at {pos}")


def tabulate(brdf: BRDF, theta_i, phi_i, theta_o, phi_o, chunk: int = 1 << 20) -> np.ndarray:
    """Evaluate ``brdf`` on the full outer-product grid of four angle axes.

    Parameters
    ----------
    brdf : BRDF
    theta_i, phi_i, theta_o, phi_o : array_like, shape (n_ti,), (n_pi,), (n_to,), (n_po,)
        Axis samples in radians.
    chunk : int
        Directions evaluated per call (bounds the memory used).

    Returns
    -------
    numpy.ndarray, shape (n_ti, n_pi, n_to, n_po, 3), float32
        ``f_r`` in 1/sr.
    """
    axes = [np.asarray(a, dtype=np.float64) for a in (theta_i, phi_i, theta_o, phi_o)]
    shape = tuple(a.shape[0] for a in axes)
    out = np.empty((int(np.prod(shape)), 3), dtype=np.float32)
    inner = shape[2] * shape[3]
    to_g, po_g = (g.ravel() for g in np.meshgrid(axes[2], axes[3], indexing="ij"))
    rows_per_chunk = max(1, chunk // inner)
    ti_pi = [(a, b) for a in axes[0] for b in axes[1]]
    for start in range(0, len(ti_pi), rows_per_chunk):
        block = ti_pi[start:start + rows_per_chunk]
        ti = np.repeat([b[0] for b in block], inner)
        pi_ = np.repeat([b[1] for b in block], inner)
        to = np.tile(to_g, len(block))
        po = np.tile(po_g, len(block))
        out[start * inner:(start + len(block)) * inner] = brdf.evaluate(ti, pi_, to, po)
    return out.reshape(shape + (3,))
