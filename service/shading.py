"""Shading a BRDF from a direction table: no renderer, one BRDF evaluation per lit pixel.

Radiance at a lit pixel (mask 1), for a point light of radiant intensity I (W/sr):

    L = f_r(w_i, w_o) * cos(theta_i) * I / d^2                  (W m^-2 sr^-1)

(the rendering equation for a point source, e.g. Pharr, Jakob, Humphreys, *PBRT* 4th ed.,
Section 12.1).  Background (mask 0) and dark pixels (mask 2 shadowed, 3 facing away) are 0:
the scene has no ambient light.  Pure numerics: no I/O.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass

import numba
import numpy as np

from brdfdiff.brdf.values import planar_values
from brdfdiff.infra.kernel_cache import kernel

__all__ = ["ShadingTable", "shade"]


@dataclass(frozen=True)
class ShadingTable:
    """The lit pixels of a direction table in the flat, contiguous form shading needs.

    Attributes
    ----------
    shape : tuple of int
        (H, W) of the image.
    index : ndarray of shape (N,), int64
        Flat indices of the lit pixels.
    theta_i, phi_i, theta_v, phi_v : ndarray of shape (N,), float32
        Local angles (radians) of the lit pixels.
    geometry : ndarray of shape (N,), float32
        ``cos(theta_i) / d^2`` (m^-2) of the lit pixels.
    name, digest : str
        Table name and content digest (for reproducibility records).
    """

    shape: tuple[int, int]
    index: np.ndarray
    theta_i: np.ndarray
    phi_i: np.ndarray
    theta_v: np.ndarray
    phi_v: np.ndarray
    geometry: np.ndarray
    mask: np.ndarray
    name: str = ""
    digest: str = ""

    @classmethod
    def from_arrays(cls, data: dict, name: str = "", digest: str = "") -> ShadingTable:
        """Build from a mapping with the table datasets (``theta_i`` ... ``mask``)."""
        mask = np.asarray(data["mask"])
        lit = (mask == 1).ravel()
        index = np.flatnonzero(lit)

        def take(key):
            # read-only: the table is shared (the store's cache) and a user BRDF may not
            # write into its angles; one read-only specialisation of each BRDF kernel then
            # serves the shading and the blind-spot samples (brdfdiff.precompute.prebuild)
            a = np.ascontiguousarray(np.asarray(data[key], np.float32).ravel()[index])
            a.flags.writeable = False
            return a

        th_i = take("theta_i")
        dist = take("light_distance")
        geometry = (np.cos(th_i) / (dist * dist)).astype(np.float32)
        return cls(
            shape=mask.shape, index=index, theta_i=th_i, phi_i=take("phi_i"),
            theta_v=take("theta_v"), phi_v=take("phi_v"), geometry=geometry, mask=mask,
            name=name, digest=digest,
        )

    @classmethod
    def from_table(cls, table) -> ShadingTable:
        """Build from a :class:`brdfdiff.tables.schema.LoadedTable`."""
        return cls.from_arrays(table.data, name=table.name, digest=table.digest)

    @functools.cached_property
    def shading_digest(self) -> str:
        """SHA-256 over everything shading reads: the table digest (angles and mask), the lit
        pixels' indices and their ``cos(theta_i) / d^2`` (the digest does not cover d)."""
        h = hashlib.sha256(self.digest.encode())
        for a in (self.index, self.geometry):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()

    @property
    def lit_mask(self) -> np.ndarray:
        return self.mask == 1


def shade(brdf, table: ShadingTable, intensity: float = 1.0) -> np.ndarray:
    """Linear RGB radiance image of ``brdf`` on ``table``.

    Parameters
    ----------
    brdf : brdfdiff.brdf.BRDF
        Anything with ``evaluate(theta_i, phi_i, theta_o, phi_o) -> (N, 3)``.
    table : ShadingTable
    intensity : float
        Radiant intensity of the point light (W/sr).

    Returns
    -------
    ndarray of shape (H, W, 3), float32
        Radiance; 0 at background and dark pixels.
    """
    h, w = table.shape
    image = np.zeros((h * w, 3), np.float32)
    if table.index.size:
        f = planar_values(brdf, table.theta_i, table.phi_i, table.theta_v, table.phi_v)
        _scatter(image, table.index, f, table.geometry, np.float32(intensity))
    return image.reshape(h, w, 3)


@kernel(parallel=True)
def _scatter(image, index, f, geometry, intensity):
    """image[index[k]] = f[:, k] * geometry[k] * intensity (``f`` planar, shape (3, N))."""
    for k in numba.prange(index.shape[0]):
        s = geometry[k] * intensity
        j = index[k]
        image[j, 0] = f[0, k] * s
        image[j, 1] = f[1, k] * s
        image[j, 2] = f[2, k] * s
