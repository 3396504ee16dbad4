"""Analytic test surfaces as height fields ``z = f(r, phi)`` with analytic gradients.

Six families are defined:

``surface1``
    Havran, Filip, Myszkowski (2016), Eq. 1 (Section 4).
``surface2``
    HFM16, Eq. 3 and the Appendix helpers ``HS``, ``TX``, ``m1``.
``surface3``
    HFM16, Eq. 4 and the Appendix helpers ``HS``, ``m2``.
``sphere``
    Our definition (the paper gives none): a hemisphere ``z = sqrt(rho^2 - r^2)`` of radius
    ``rho`` (default 0.2 m), with no surface outside ``r < rho``.
``blob``
    Our definition, in the spirit of Vangorp et al. (2007): a hemisphere whose rim radius and
    height carry a smooth low-frequency azimuthal displacement, see :func:`_blob`.
``waves``
    Our definition, beyond the paper: ``m`` crossed plane waves on surface2's central
    hemisphere and protruding sphere,

    .. math::

        f(x, y) = T(r)\\,\\frac{s}{\\sqrt m}\\sum_{j=0}^{m-1}
                  \\cos\\big(2\\pi\\nu\\,(x\\cos\\tfrac{\\pi j}{m} + y\\sin\\tfrac{\\pi j}{m})\\big)
                  + h_s\\,HS(r)\\,(1 - T(r)) + \\sqrt{R^2 - r^2} - R,
        \\qquad T(r) = TX(r, k, 1.5k),

    over the unit disk, with the Appendix's ``HS`` and ``TX`` (k = 0.09 m).  Parameters:
    amplitude ``s`` 0.001-0.05 m, frequency ``nu`` 2-60 cycles/m, ``m`` 2-7 wave directions
    (integer), ``R`` 1-12 m, hemisphere weight ``hs`` 0-1.  The paper's surfaces are written
    in polar coordinates: their slopes are radial or azimuthal, so with the radial tangent
    field the frame's turn about the normal follows the normal's tilt.  Plane waves tilt the
    normal toward every azimuth at every position, so the local frames fill more of the
    rotation group (measured in ``docs/optimizer.md``).  Gradient: the analytic derivative
    of each term (:func:`_waves`); the renderer adds the analytic bounds ``|w| <= s sqrt m``,
    ``|grad w| <= 2 pi nu s sqrt m`` to its sampled cell bounds.

All lengths are in metres.  The numerical kernel :func:`height_and_gradient` is a Numba
function so that the ray caster can call it per sample; everything else is plain Python.

Readings of ambiguous passages of the paper (see README, "Conventions tried"):

* surface2, ``hs_scaled``: Eq. 3 prints ``HS(r, 0.4)(1 - TX)`` inside the ``s[...]`` bracket.
  Inside, the central hemisphere of radius k = 0.09 m would be scaled to a height of
  ``s k`` (under 1 cm) and would not be "comparable to the baseline sphere" (Section 6).  We
  default to ``hs_scaled = 0`` (HS outside the bracket, a true hemisphere); ``1`` is the
  literal reading.
* surface3, ``m2_threshold``: the Appendix's ``m2(r, s)`` sets ``r = 0`` when ``r <= s``,
  using the amplitude scale s as the threshold.  The default is that literal reading
  (``m2_threshold = s``); any other value in metres may be given.
* surface3, nr/na: the Appendix table gives nr = 15, na = 9 although the text gives nr the
  range 2-9; ``swap`` readings are expressed simply by passing other parameter values, and
  the measured effect is reported in the README.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.fastmath import atan2_fast, sincos
from brdfdiff.infra.kernel_cache import kernel

__all__ = [
    "SURFACES",
    "SurfaceSpec",
    "ParamRange",
    "surface_spec",
    "resolve_surface_params",
    "height_and_gradient",
    "kernel_params",
    "KERNEL_PARAMS",
    "evaluate_surface",
    "HS_RADIUS",
]

#: Radius k of the hemisphere of the Appendix helper ``HS`` (metres).
HS_RADIUS = 0.09

KIND_SPHERE = 0
KIND_BLOB = 1
KIND_SURFACE1 = 2
KIND_SURFACE2 = 3
KIND_SURFACE3 = 4
KIND_WAVES = 5

# Blob shape constants (our definition): rim radius modulation and height modulation.
_BLOB_A3 = 0.12  # amplitude of the 3-lobed rim modulation
_BLOB_A2 = 0.08  # amplitude of the 2-lobed rim modulation
_BLOB_PHASE2 = 0.7  # phase of the 2-lobed modulation (rad)
_BLOB_C = 0.25  # amplitude of the 2-lobed height modulation


@dataclass(frozen=True)
class ParamRange:
    """Allowed closed interval of one parameter, with its unit and default."""

    name: str
    low: float
    high: float
    default: float
    unit: str
    doc: str


@dataclass(frozen=True)
class SurfaceSpec:
    """A surface family: its kernel id, its parameters (paper names) and its domain."""

    name: str
    kind: int
    params: tuple[ParamRange, ...]
    reference: str
    domain_radius: float = 1.0
    options: dict = field(default_factory=dict)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)


_SHAPE_S = ParamRange("s", 0.02, 0.12, 0.06, "-", "amplitude scale")
_SHAPE_R = ParamRange("R", 1.0, 12.0, 4.3, "m", "radius of the sphere protruding from below")

SURFACES: dict[str, SurfaceSpec] = {
    "sphere": SurfaceSpec(
        "sphere",
        KIND_SPHERE,
        (ParamRange("rho", 0.05, 0.3, 0.2, "m", "hemisphere radius"),),
        "brdfdiff definition: hemisphere z = sqrt(rho^2 - r^2), r < rho",
        domain_radius=0.3,
    ),
    "blob": SurfaceSpec(
        "blob",
        KIND_BLOB,
        (ParamRange("rho", 0.05, 0.25, 0.2, "m", "mean rim radius"),),
        "brdfdiff definition after Vangorp et al. 2007: displaced hemisphere",
        domain_radius=0.25 * (1 + _BLOB_A3 + _BLOB_A2),
    ),
    "surface1": SurfaceSpec(
        "surface1",
        KIND_SURFACE1,
        (
            _SHAPE_S,
            ParamRange("nr", 2.0, 9.0, 8.0, "cycles", "cycles along the radius"),
            ParamRange("na", 3.0, 15.0, 5.0, "cycles", "cycles along the azimuth"),
            _SHAPE_R,
        ),
        "Havran, Filip, Myszkowski 2016, Eq. 1",
    ),
    "surface2": SurfaceSpec(
        "surface2",
        KIND_SURFACE2,
        (
            ParamRange("s", 0.02, 0.12, 0.091, "-", "amplitude scale"),
            ParamRange("nr", 2.0, 15.0, 14.5, "cycles", "cycles per radius"),
            ParamRange("na", 3.0, 15.0, 6.0, "cycles", "cycles per azimuth (Eq. 3 uses 2 na)"),
            ParamRange("R", 1.0, 12.0, 5.2, "m", "radius of the sphere protruding from below"),
            ParamRange("hs_scaled", 0.0, 1.0, 0.0, "flag", "1: HS inside the s[...] bracket"),
        ),
        "Havran, Filip, Myszkowski 2016, Eq. 3 and Appendix",
    ),
    "surface3": SurfaceSpec(
        "surface3",
        KIND_SURFACE3,
        (
            ParamRange("s", 0.02, 0.12, 0.047, "-", "amplitude scale"),
            ParamRange("nr", 2.0, 15.0, 15.0, "folds", "zig-zag moves across the diameter"),
            ParamRange("na", 3.0, 15.0, 9.0, "cycles", "cycles per azimuth"),
            ParamRange("R", 1.0, 12.0, 1.9, "m", "radius of the sphere protruding from below"),
            ParamRange("m2_threshold", 0.0, 0.5, -1.0, "m", "m2 clamp radius; -1 means s"),
        ),
        "Havran, Filip, Myszkowski 2016, Eq. 4 and Appendix",
    ),
    "waves": SurfaceSpec(
        "waves",
        KIND_WAVES,
        (
            ParamRange("s", 0.001, 0.05, 0.01, "m", "amplitude"),
            ParamRange("nu", 2.0, 60.0, 12.0, "cycles/m", "spatial frequency of each wave"),
            ParamRange("m", 2.0, 7.0, 3.0, "waves", "number of wave directions"),
            ParamRange("R", 1.0, 12.0, 4.0, "m", "radius of the sphere protruding from below"),
            ParamRange("hs", 0.0, 1.0, 1.0, "-", "weight of the central hemisphere HS"),
        ),
        "brdfdiff definition: crossed plane waves on a spherical cap",
    ),
}


def surface_spec(name: str) -> SurfaceSpec:
    """Return the :class:`SurfaceSpec` of ``name`` or raise ``ValueError`` naming the choices."""
    try:
        return SURFACES[name]
    except KeyError:
        raise InvalidInput(
            f"unknown surface {name!r}; choose one of {', '.join(SURFACES)}"
        ) from None


def resolve_surface_params(name: str, params: dict | None = None) -> tuple[dict, np.ndarray]:
    """Fill defaults, check ranges and pack the parameters for the kernel.

    Parameters
    ----------
    name : str
        Surface family.
    params : dict, optional
        Parameter values by paper name; missing ones take their defaults.

    Returns
    -------
    resolved : dict
        Every parameter by name (floats), as recorded in the table file.
    packed : ndarray of shape (n_params,)
        float64 vector in the kernel's order.

    Raises
    ------
    ValueError
        Unknown parameter name or a value outside its range (the message names both).
    """
    spec = surface_spec(name)
    params = dict(params or {})
    unknown = set(params) - set(spec.param_names)
    if unknown:
        raise InvalidInput(
            f"surface {name}: unknown parameter(s) {', '.join(sorted(unknown))}; "
            f"expected {', '.join(spec.param_names)}"
        )
    resolved = {}
    for p in spec.params:
        value = float(params.get(p.name, p.default))
        if not math.isfinite(value):
            raise InvalidInput(f"surface {name}: parameter {p.name} must be finite, got {value}")
        special = p.name == "m2_threshold" and value == -1.0
        if not special and not (p.low <= value <= p.high):
            raise InvalidInput(
                f"surface {name}: parameter {p.name}={value:g} outside [{p.low:g}, {p.high:g}]"
            )
        resolved[p.name] = value
    packed = np.array([resolved[n] for n in spec.param_names], dtype=np.float64)
    if spec.kind == KIND_SURFACE3 and packed[4] < 0:
        packed[4] = packed[0]
    return resolved, packed


#: Length of the parameter tuple the kernels take (the largest family has 5 parameters).
KERNEL_PARAMS = 8


def kernel_params(packed) -> tuple[float, ...]:
    """The packed parameters as the fixed-length tuple the Numba kernels take.

    A tuple is passed by value, whereas every call that receives an array increments and
    decrements its reference count with atomic instructions: with the parameters as an array,
    these took 27 % of the ray-casting time (``perf``, surface2 at 1280 x 960), because the
    surface is evaluated about ten times per ray through non-inlined calls.  Padding to one
    length keeps one compiled specialisation for every family.

    Parameters
    ----------
    packed : array_like of shape (n_params,), n_params <= :data:`KERNEL_PARAMS`
        As returned by :func:`resolve_surface_params`.

    Returns
    -------
    tuple of :data:`KERNEL_PARAMS` floats
        The values, then zeros.
    """
    values = [float(v) for v in np.asarray(packed, np.float64).ravel()]
    if len(values) > KERNEL_PARAMS:
        raise InvalidInput(f"{len(values)} surface parameters, at most {KERNEL_PARAMS} supported")
    return tuple(values + [0.0] * (KERNEL_PARAMS - len(values)))


# ---------------------------------------------------------------------------------------------
# Numba kernels.  Each returns (f, df/dr, df/dphi, inside) in polar form; ``p`` is the tuple of
# :func:`kernel_params`.


@kernel(inline="always")
def _hs(r):
    """Appendix ``HS``: hemisphere of radius k with a concave fillet down to -k (m)."""
    k = HS_RADIUS
    if r < k:
        h = math.sqrt(max(k * k - r * r, 0.0))
        dh = -r / h if h > 1e-300 else -1e300
        return h, dh
    elif r < 2.0 * k:
        q = 2.0 * k - r
        w = math.sqrt(max(k * k - q * q, 0.0))
        dh = -q / w if w > 1e-300 else -1e300
        return -w, dh
    return -k, 0.0


@kernel(inline="always")
def _tx(x, t1, t2):
    """Appendix ``TX``: quintic smoothstep from 0 at ``t1`` to 1 at ``t2``."""
    v = (x - t1) / (t2 - t1)
    if v <= 0.0:
        return 0.0, 0.0
    if v >= 1.0:
        return 1.0, 0.0
    val = v * v * v * (v * (6.0 * v - 15.0) + 10.0)
    dval = 30.0 * v * v * (v - 1.0) * (v - 1.0) / (t2 - t1)
    return val, dval


@kernel(inline="always")
def _cap(R, r):
    """Protruding sphere term ``sqrt(R^2 - r^2) - R`` and its r-derivative."""
    q = math.sqrt(R * R - r * r)
    return q - R, -r / q


@kernel(inline="always")
def _angle(c, s):
    """phi in [0, 2 pi) from (cos phi, sin phi)."""
    phi = atan2_fast(s, c)
    if phi < 0.0:
        phi += 2.0 * math.pi
    return phi


@kernel(inline="always")
def _sincos_multiple(k, c, s):
    """(sin k phi, cos k phi) from (cos phi, sin phi) = (c, s).

    For an integer 0 < k <= 64 by binary powers of c + i s (de Moivre; about k ulp of error),
    which saves an atan2 and a sin/cos per evaluation; otherwise through phi.
    """
    ki = int(k)
    if ki == k and 0 < ki <= 64:
        rr, ri = 1.0, 0.0
        br, bi = c, s
        n = ki
        while n > 0:
            if n & 1:
                rr, ri = rr * br - ri * bi, rr * bi + ri * br
            n >>= 1
            if n:
                br, bi = br * br - bi * bi, 2.0 * br * bi
        return ri, rr
    return sincos(k * _angle(c, s))


@kernel
def _surface1(p, r, c0, s0):
    s, nr, na, R = p[0], p[1], p[2], p[3]
    a, ca = _sincos_multiple(na, c0, s0)
    sr, c = sincos(nr * math.pi * r)
    b = (r + 1.0) * c
    cap, dcap = _cap(R, r)
    f = s * a * b + cap
    db = c - (r + 1.0) * nr * math.pi * sr
    fr = s * a * db + dcap
    fphi = s * na * ca * b
    return f, fr, fphi


@kernel
def _surface2(p, r, c0, s0):
    s, nr, na, R, hs_scaled = p[0], p[1], p[2], p[3], p[4]
    k = HS_RADIUS
    t1 = 1.0 * k
    t2 = 1.5 * k
    t, dt = _tx(r, t1, t2)
    pa, cpa = _sincos_multiple(2.0 * na, c0, s0)
    if r >= t1:
        m = ((r - t1) * nr + 0.25) * math.pi
        dm = nr * math.pi
    else:
        m = 0.0
        dm = 0.0
    sm, cm = sincos(m)
    h, dh = _hs(r)
    w = s if hs_scaled > 0.5 else 1.0
    cap, dcap = _cap(R, r)
    f = s * t * pa * cm + w * h * (1.0 - t) + cap
    fr = s * pa * (dt * cm - t * sm * dm) + w * (dh * (1.0 - t) - h * dt) + dcap
    fphi = s * t * 2.0 * na * cpa * cm
    return f, fr, fphi


@kernel
def _surface3(p, r, c0, s0):
    s, nr, na, R, thr = p[0], p[1], p[2], p[3], p[4]
    if r <= thr:
        m = 0.0
        dm = 0.0
    else:
        m = r
        dm = 1.0
    snm, cnm = sincos(nr * math.pi * m)
    darg_dm = cnm * nr * math.pi
    q = math.sqrt(R * R - m * m)
    h, dh = _hs(r)
    # sin/cos of arg = na phi + sin(nr pi m) by the angle-addition formulas.
    sn_a, cs_a = _sincos_multiple(na, c0, s0)
    sn_b, cs_b = sincos(snm)
    sa = sn_a * cs_b + cs_a * sn_b
    ca = cs_a * cs_b - sn_a * sn_b
    f = s * (10.0 * m * m * sa + q) + h
    dfdm = s * (20.0 * m * sa + 10.0 * m * m * ca * darg_dm - m / q)
    fr = dfdm * dm + dh
    fphi = s * 10.0 * m * m * ca * na
    return f, fr, fphi


@kernel
def _waves(p, x, y, r):
    s, nu, m, R, hs = p[0], p[1], p[2], p[3], p[4]
    mi = int(m)
    k = 2.0 * math.pi * nu
    w = 0.0
    wx = 0.0
    wy = 0.0
    for j in range(mi):
        sa, ca = sincos(math.pi * j / mi)
        sw, cw = sincos(k * (x * ca + y * sa))
        w += cw
        wx -= k * sw * ca
        wy -= k * sw * sa
    norm = s / math.sqrt(mi)
    w *= norm
    wx *= norm
    wy *= norm
    t, dt = _tx(r, HS_RADIUS, 1.5 * HS_RADIUS)
    h, dh = _hs(r)
    cap, dcap = _cap(R, r)
    f = t * w + hs * h * (1.0 - t) + cap
    # radial part of the gradient: d/dr of t, h and the cap
    gr = dt * w + hs * (dh * (1.0 - t) - h * dt) + dcap
    inv_r = 1.0 / r if r > 1e-12 else 0.0
    return f, t * wx + gr * x * inv_r, t * wy + gr * y * inv_r


@kernel
def _blob_rim(rho0, phi):
    rim = rho0 * (
        1.0 + _BLOB_A3 * math.cos(3.0 * phi) + _BLOB_A2 * math.sin(2.0 * phi + _BLOB_PHASE2)
    )
    drim = rho0 * (
        -3.0 * _BLOB_A3 * math.sin(3.0 * phi) + 2.0 * _BLOB_A2 * math.cos(2.0 * phi + _BLOB_PHASE2)
    )
    return rim, drim


@kernel
def _blob(p, r, phi):
    """Blob: ``f = rho(phi) sqrt(1 - u^2) (1 + c u^2 cos 2phi)``, ``u = r / rho(phi)``.

    ``rho(phi) = rho0 (1 + 0.12 cos 3phi + 0.08 sin(2phi + 0.7))``.  Returns inside = False
    for ``u >= 1``.
    """
    rim, drim = _blob_rim(p[0], phi)
    u = r / rim
    if u >= 1.0:
        return 0.0, 0.0, 0.0, False
    sq = math.sqrt(1.0 - u * u)
    c2 = math.cos(2.0 * phi)
    d = 1.0 + _BLOB_C * u * u * c2
    f = rim * sq * d
    dfdu = rim * (-u / sq) * d + rim * sq * (2.0 * _BLOB_C * u * c2)
    fr = dfdu / rim
    dd_dphi = -2.0 * _BLOB_C * u * u * math.sin(2.0 * phi)
    fphi = drim * sq * d + dfdu * (-u * drim / rim) + rim * sq * dd_dphi
    return f, fr, fphi, True


@kernel
def height_and_gradient(kind, p, x, y):
    """Height and Cartesian gradient of a surface at world point (x, y).

    Parameters
    ----------
    kind : int
        Kernel id of the family (``SurfaceSpec.kind``).
    p : tuple of float
        Packed parameters (:func:`kernel_params` of :func:`resolve_surface_params`).
    x, y : float
        World coordinates (m).

    Returns
    -------
    f, fx, fy : float
        Height z (m) and its partial derivatives dz/dx, dz/dy (dimensionless).
    inside : bool
        False where (x, y) lies outside the surface's domain (no surface there).
    """
    r = math.sqrt(x * x + y * y)
    if r > 1e-12:
        inv_r = 1.0 / r  # one division instead of four
        c = x * inv_r
        sn = y * inv_r
    else:
        inv_r = 0.0
        c = 1.0
        sn = 0.0
    if kind == KIND_SPHERE:
        rho = p[0]
        if r >= rho:
            return 0.0, 0.0, 0.0, False
        z = math.sqrt(rho * rho - r * r)
        return z, -x / z, -y / z, True
    if kind == KIND_WAVES:
        if r >= 1.0:
            return 0.0, 0.0, 0.0, False
        f, fx, fy = _waves(p, x, y, r)
        return f, fx, fy, True
    if kind == KIND_BLOB:
        f, fr, fphi, inside = _blob(p, r, _angle(c, sn))
        if not inside:
            return 0.0, 0.0, 0.0, False
    else:
        if r >= 1.0:
            return 0.0, 0.0, 0.0, False
        if kind == KIND_SURFACE1:
            f, fr, fphi = _surface1(p, r, c, sn)
        elif kind == KIND_SURFACE2:
            f, fr, fphi = _surface2(p, r, c, sn)
        else:
            f, fr, fphi = _surface3(p, r, c, sn)
    if r > 1e-12:
        fx = fr * c - fphi * sn * inv_r
        fy = fr * sn + fphi * c * inv_r
    else:
        fx = 0.0
        fy = 0.0
    return f, fx, fy, True


@kernel(parallel=True)
def _evaluate_many(kind, p, x, y, out):
    for i in numba.prange(x.shape[0]):
        f, fx, fy, inside = height_and_gradient(kind, p, x[i], y[i])
        if inside:
            out[i, 0] = f
            out[i, 1] = fx
            out[i, 2] = fy
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            out[i, 2] = np.nan


def evaluate_surface(
    name: str, params: dict | None, x, y
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised height and gradient, NaN outside the domain.

    Parameters
    ----------
    name : str
        Surface family.
    params : dict or None
        Parameters (defaults where missing).
    x, y : array_like of shape (...)
        World coordinates (m).

    Returns
    -------
    z, dzdx, dzdy : ndarray of shape (...)
    """
    spec = surface_spec(name)
    _, packed = resolve_surface_params(name, params)
    xa, ya = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
    out = np.empty((xa.size, 3))
    _evaluate_many(spec.kind, kernel_params(packed), xa.ravel().copy(), ya.ravel().copy(), out)
    shape = xa.shape
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)
