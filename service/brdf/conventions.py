"""The argument conventions a user BRDF may take, and the conversions from brdfdiff's angles.

brdfdiff evaluates every BRDF at local spherical angles ``(theta_i, phi_i, theta_o, phi_o)``
(:mod:`brdfdiff.brdf.base`): local frame ``z`` = surface normal, ``x`` = tangent,
``y = z x x`` the bitangent; ``theta`` from the normal, ``phi = atan2(y, x)`` counter-clockwise
from the tangent toward the bitangent seen from above the surface (radians); ``i`` the
direction toward the light, ``o`` the direction toward the viewer, both pointing away from
the surface.  A user BRDF (:class:`brdfdiff.api.UserBRDF`) may take instead:

``"spherical"``
    ``f(theta_i, phi_i, theta_o, phi_o)``: those four (N,) arrays, as given.
``"cartesian"``
    ``f(wi, wo)``: unit vectors of shape (N, 3) in the same local frame,
    ``w = (sin theta cos phi, sin theta sin phi, cos theta)``; ``wi`` toward the light, ``wo``
    toward the viewer, both away from the surface (as the local-frame ``eval`` of a
    renderer's BSDF such as Mitsuba's takes them; Mitsuba names them the other way round,
    its ``si.wi`` toward the camera and ``wo`` toward the emitter, and multiplies by the
    cosine: pass ``lambda wi, wo: bsdf_eval(wo, wi) / wi[:, 2:3]``).
``"rusinkiewicz"``
    ``f(theta_h, theta_d, phi_d)`` for an isotropic BRDF, ``f(theta_h, phi_h, theta_d,
    phi_d)`` for one declared anisotropic (``isotropic=False``): the half/difference angles of
    Rusinkiewicz (1998), with MERL's conventions (Matusik et al. 2003, ``BRDFRead.cpp``
    ``std_coords_to_half_diff_coords``, as :mod:`brdfdiff.brdf.measured.merl` reads tables):
    ``h = (wi + wo) / |wi + wo|``, ``theta_h`` its polar angle in [0, pi/2], ``phi_h`` its
    azimuth in [0, 2 pi); the difference vector ``d = R_y(-theta_h) R_z(-phi_h) wi`` (``wi``
    turned so that ``h`` becomes the normal), ``theta_d`` its polar angle in [0, pi/2],
    ``phi_d = atan2(d_y, d_x)`` in [0, 2 pi).  Reciprocity (swapping ``wi`` and ``wo``) maps
    ``phi_d`` to ``phi_d + pi``; MERL files store ``phi_d`` in [0, pi) only
    (``phi_d mod pi``).  ``theta_h`` and ``theta_d`` are those of
    :func:`brdfdiff.precompute.frames.half_diff_xyz`.

The conversions are vectorised numpy and keep float32 input in float32 (float64 otherwise).

References
----------
S. Rusinkiewicz, "A New Change of Variables for Efficient BRDF Representation", Rendering
Techniques (EGWR) 1998, pp. 11-22.
W. Matusik, H. Pfister, M. Brand, L. McMillan, "A Data-Driven Reflectance Model", ACM TOG 22(3)
(SIGGRAPH) 2003.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CONVENTIONS", "spherical_to_cartesian", "spherical_to_rusinkiewicz",
           "convention_arguments"]

#: The argument conventions of a user BRDF (see the module docstring).
CONVENTIONS = ("spherical", "cartesian", "rusinkiewicz")


def _float_arrays(*arrays):
    """The arrays as float32 when all are float32, else float64."""
    arrays = [np.asarray(a) for a in arrays]
    dtype = np.float32 if all(a.dtype == np.float32 for a in arrays) else np.float64
    return [a.astype(dtype, copy=False) for a in arrays]


def spherical_to_cartesian(theta_i, phi_i, theta_o, phi_o) -> tuple[np.ndarray, np.ndarray]:
    """Local unit vectors of direction pairs given by their spherical angles.

    Parameters
    ----------
    theta_i, phi_i, theta_o, phi_o : array_like, shape (N,)
        Polar angles and azimuths in radians (module docstring).

    Returns
    -------
    wi, wo : ndarray of shape (N, 3), C-contiguous
        ``(sin theta cos phi, sin theta sin phi, cos theta)`` of each; float32 when all four
        inputs are float32, else float64.
    """
    ti, pi_, to, po = _float_arrays(theta_i, phi_i, theta_o, phi_o)
    out = []
    for t, p in ((ti, pi_), (to, po)):
        w = np.empty((t.shape[0], 3), t.dtype)
        st = np.sin(t)
        np.multiply(st, np.cos(p), out=w[:, 0])
        np.multiply(st, np.sin(p), out=w[:, 1])
        np.cos(t, out=w[:, 2])
        out.append(w)
    return out[0], out[1]


def spherical_to_rusinkiewicz(theta_i, phi_i, theta_o, phi_o,
                              phi_h: bool = True) -> tuple[np.ndarray, ...]:
    """Rusinkiewicz's half/difference angles of direction pairs, with MERL's conventions.

    ``h = (wi + wo) / |wi + wo|``; ``d = R_y(-theta_h) R_z(-phi_h) wi`` (Rusinkiewicz 1998,
    eq. 2; MERL ``std_coords_to_half_diff_coords``).  Evaluated without forming the rotations:
    with ``s = |h_xy| = sin theta_h``, ``d_z = wi . h``, ``s d_x = h_z (h_x wi_x + h_y wi_y) -
    s^2 wi_z`` and ``s d_y = h_x wi_y - h_y wi_x``, so ``phi_d = atan2(s d_y, s d_x)``;
    ``theta_h = atan2(s, h_z)`` and ``theta_d = atan2(|wi x h|, wi . h)`` (accurate near 0 and
    pi/2).  Where ``h`` is the normal (``s = 0``), ``phi_h = 0`` and ``phi_d = phi_i``.

    Parameters
    ----------
    theta_i, phi_i, theta_o, phi_o : array_like, shape (N,)
        Local spherical angles in radians, ``i`` toward the light, ``o`` toward the viewer.
    phi_h : bool
        Also compute ``phi_h`` (else None is returned in its place; an isotropic BRDF does not
        take it).

    Returns
    -------
    theta_h, phi_h, theta_d, phi_d : ndarray of shape (N,)
        Radians: ``theta_h`` in [0, pi/2] for directions above the horizon, ``phi_h`` and
        ``phi_d`` in [0, 2 pi), ``theta_d`` in [0, pi/2]; float32 when all four inputs are
        float32, else float64.
    """
    ti, pi_, to, po = _float_arrays(theta_i, phi_i, theta_o, phi_o)
    sti, cti, spi, cpi = np.sin(ti), np.cos(ti), np.sin(pi_), np.cos(pi_)
    sto = np.sin(to)
    ix, iy, iz = sti * cpi, sti * spi, cti
    hx = ix + sto * np.cos(po)
    hy = iy + sto * np.sin(po)
    hz = iz + np.cos(to)
    inv = hx * hx
    inv += hy * hy
    inv += hz * hz
    np.sqrt(inv, out=inv)
    np.maximum(inv, inv.dtype.type(1e-30), out=inv)
    np.divide(1, inv, out=inv)
    hx *= inv
    hy *= inv
    hz *= inv
    s2 = hx * hx
    s2 += hy * hy
    theta_h = np.arctan2(np.sqrt(s2), hz)
    a = hx * ix
    a += hy * iy
    cos_d = hz * iz
    cos_d += a                                  # d_z = wi . h
    sdy = hx * iy
    sdy -= hy * ix                              # s d_y = (h x wi)_z
    sdx = hz * a
    sdx -= s2 * iz                              # s d_x
    phi_d = np.arctan2(sdy, sdx)
    pole = s2 == 0
    if pole.any():
        phi_d[pole] = np.mod(pi_[pole], phi_d.dtype.type(2 * np.pi))
    cx = iy * hz
    cx -= iz * hy
    cy = iz * hx
    cy -= ix * hz
    cross = cx * cx
    cross += cy * cy
    cross += sdy * sdy                          # |wi x h|^2
    theta_d = np.arctan2(np.sqrt(cross, out=cross), cos_d)
    azimuth = _wrap(np.arctan2(hy, hx)) if phi_h else None
    return theta_h, azimuth, theta_d, _wrap(phi_d)


def _wrap(phi: np.ndarray) -> np.ndarray:
    """``phi`` (from atan2, in [-pi, pi], or an angle in [0, 2 pi)) wrapped into [0, 2 pi),
    in its own dtype, in place."""
    two_pi = phi.dtype.type(2 * np.pi)
    phi += (phi < 0) * two_pi  # arithmetic: a masked add is 10x slower on random masks
    phi[phi >= two_pi] = 0  # -tiny + 2 pi rounds to 2 pi (a sparse mask: cheap)
    return phi


def convention_arguments(convention: str, isotropic: bool | None, theta_i, phi_i, theta_o,
                         phi_o) -> tuple[np.ndarray, ...]:
    """The arguments a user BRDF of ``convention`` is called with.

    Parameters
    ----------
    convention : {"spherical", "cartesian", "rusinkiewicz"}
    isotropic : bool or None
        ``False`` (declared anisotropic) gives ``phi_h`` to a ``"rusinkiewicz"`` BRDF.
    theta_i, phi_i, theta_o, phi_o : ndarray of shape (N,)
        brdfdiff's local angles, radians.

    Returns
    -------
    tuple of ndarray
        ``(theta_i, phi_i, theta_o, phi_o)``, ``(wi, wo)`` ((N, 3) each), or
        ``(theta_h, theta_d, phi_d)`` / ``(theta_h, phi_h, theta_d, phi_d)``.
    """
    if convention == "spherical":
        return theta_i, phi_i, theta_o, phi_o
    if convention == "cartesian":
        return spherical_to_cartesian(theta_i, phi_i, theta_o, phi_o)
    anisotropic = isotropic is False
    theta_h, phi_h, theta_d, phi_d = spherical_to_rusinkiewicz(theta_i, phi_i, theta_o, phi_o,
                                                               phi_h=anisotropic)
    if anisotropic:
        return theta_h, phi_h, theta_d, phi_d
    return theta_h, theta_d, phi_d
