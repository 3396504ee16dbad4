"""RGL material database ``.bsdf`` tensor files (Dupuy & Jakob, "An adaptive parameterization
for efficient material acquisition and rendering", ACM TOG 37(6), SIGGRAPH Asia 2018).

Container (Mitsuba "tensor_file", little-endian): 12-byte magic ``b"tensor_file\\0"``, version
``(1, 0)`` as two uint8, uint32 field count, then per field: uint16 name length, name (UTF-8),
uint16 ndim, uint8 dtype code (1 u8, 2 i8, 3 u16, 4 i16, 5 u32, 6 i32, 7 u64, 8 i64, 9 f16,
10 f32, 11 f64), uint64 data offset, ndim x uint64 shape; field data in C order at its offset.

RGB files hold ``theta_i`` (Nt,), ``phi_i`` (Np,), ``ndf`` (H', W'), ``sigma`` (H'', W''),
``vndf`` and ``luminance`` (Np, Nt, H, W), ``rgb`` (Np, Nt, 3, H, W) float32, ``jacobian``
uint8[1] and ``description`` uint8[...]. The material is isotropic iff ``Np <= 2``.

Evaluation follows ``powitacq_rgb.inl`` (``BRDF::eval``) of rgl-epfl/brdf-loader::

    wm = normalize(wi + wo); u(theta, phi) = (sqrt(2 theta / pi), (phi + pi) / (2 pi))
    u_wi = u(theta_i, phi_i); u_wm = u(theta_m, phi_m - phi_i if isotropic else phi_m), wrapped
    s = vndf.invert(u_wm | phi_i, theta_i)
    f_r = max(0, rgb.eval(s | phi_i, theta_i, c)) * ndf.eval(u_wm) / (4 sigma.eval(u_wi))

Missing measurements: the format has none.  Every field is a complete tensor, NaN and Inf are
rejected, and so are negative densities (``ndf``, ``sigma``, ``vndf``); negative ``rgb``
values are the fit's ringing, not a marker, and are clamped to 0 as the authors' loader does.
So an RGL BRDF has no ``missing_samples`` and never leaves a pixel out (README, "Missing
measurements").

``vndf`` is a marginal-conditional warp over a bilinear density ("Marginal2D", Mitsuba 2
``warp.h``), conditioned on ``(phi_i, theta_i)`` with linear interpolation between the
per-parameter slices, each normalised to unit mass; ``ndf``, ``sigma`` and ``rgb`` are plain
bilinear interpolants. This module re-implements the warp (forward :func:`marginal_sample` and
inverse :func:`marginal_invert`) in numba.

:func:`tabulate_microfacet_rgl` writes a synthetic file from an analytic microfacet BRDF
(GGX NDF), used to test the reader against the analytic model.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
from numba import prange

from brdfdiff.infra.kernel_cache import kernel

from ..base import HALF_PI, BRDFError, prepare_angles
from .common import MeasuredBRDF, atomic_write_bytes, check_finite

__all__ = ["RGLBRDF", "parse_tensor", "encode_tensor", "parse_rgl_bytes", "read_rgl",
           "write_tensor", "build_warp", "marginal_invert", "marginal_sample",
           "tabulate_microfacet_rgl"]

MAGIC = b"tensor_file\x00"
DTYPES = {1: "<u1", 2: "<i1", 3: "<u2", 4: "<i2", 5: "<u4", 6: "<i4", 7: "<u8", 8: "<i8",
          9: "<f2", 10: "<f4", 11: "<f8"}
DTYPE_CODES = {np.dtype(v).str: k for k, v in DTYPES.items()}
ONE_MINUS_EPS = 0.999999940395355225


# ------------------------------------------------------------------------------- container

def parse_tensor(data: bytes, filename: str) -> dict[str, np.ndarray]:
    """Parse a tensor file into ``{field name: array}``.

    Raises
    ------
    BRDFError
        Bad magic or version, truncated header or field data, unknown dtype.
    """
    where = f"{filename}: RGL tensor file"
    if len(data) < 18:
        raise BRDFError(f"{where} truncated: {len(data)} bytes, shorter than the header")
    if data[:12] != MAGIC:
        raise BRDFError(f"{where}: bad magic {data[:12]!r}, expected {MAGIC!r}")
    if tuple(data[12:14]) != (1, 0):
        raise BRDFError(f"{where}: unsupported version {tuple(data[12:14])}, expected (1, 0)")
    (n_fields,) = struct.unpack_from("<I", data, 14)
    pos = 18
    fields = {}
    try:
        for _ in range(n_fields):
            (name_len,) = struct.unpack_from("<H", data, pos)
            pos += 2
            name = data[pos:pos + name_len].decode("utf-8")
            if len(name.encode()) != name_len:
                raise struct.error
            pos += name_len
            ndim, code, offset = struct.unpack_from("<HBQ", data, pos)
            pos += 11
            shape = struct.unpack_from(f"<{ndim}Q", data, pos)
            pos += 8 * ndim
            if code not in DTYPES:
                raise BRDFError(f"{where}: field {name!r} has unknown dtype code {code}")
            dtype = np.dtype(DTYPES[code])
            count = int(np.prod(shape, dtype=np.int64)) if ndim else 1
            end = offset + count * dtype.itemsize
            if end > len(data):
                raise BRDFError(f"{where} truncated: field {name!r} needs bytes up to {end}, "
                                f"file has {len(data)}")
            fields[name] = np.frombuffer(data, dtype=dtype, count=count,
                                         offset=offset).reshape(shape)
    except (struct.error, UnicodeDecodeError):
        raise BRDFError(f"{where} truncated or corrupt: field table ends at byte {pos} of "
                        f"{len(data)} ({n_fields} fields declared)") from None
    return fields


def encode_tensor(fields: dict[str, np.ndarray]) -> bytes:
    """Encode ``{name: array}`` as tensor-file bytes (data 8-byte aligned, C order)."""
    arrays = {k: np.ascontiguousarray(v) for k, v in fields.items()}
    header_len = 18 + sum(2 + len(k.encode()) + 11 + 8 * v.ndim for k, v in arrays.items())
    offset = (header_len + 7) // 8 * 8
    header = [MAGIC, bytes([1, 0]), struct.pack("<I", len(arrays))]
    blobs = []
    for name, arr in arrays.items():
        arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
        code = DTYPE_CODES[arr.dtype.str]
        header.append(struct.pack("<H", len(name.encode())) + name.encode())
        header.append(struct.pack("<HBQ", arr.ndim, code, offset))
        header.append(struct.pack(f"<{arr.ndim}Q", *arr.shape))
        raw = arr.tobytes()
        blobs.append((offset, raw))
        offset = (offset + len(raw) + 7) // 8 * 8
    out = bytearray(b"".join(header))
    for off, raw in blobs:
        out.extend(b"\0" * (off - len(out)))
        out.extend(raw)
    return bytes(out)


def write_tensor(path, fields: dict[str, np.ndarray]) -> None:
    """Write a tensor file atomically."""
    atomic_write_bytes(path, encode_tensor(fields))


# ------------------------------------------------------------------------------- Marginal2D

def build_warp(density: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-slice normalised density and CDFs of a conditional 2-D distribution.

    Parameters
    ----------
    density : numpy.ndarray, shape (P0, P1, H, W)
        Non-negative bilinear density per parameter slice; rows ``y`` (H) are sampled first
        (marginal), columns ``x`` (W) second (conditional), as in Mitsuba's ``Marginal2D``.

    Returns
    -------
    data : ndarray, shape (P0, P1, H, W), float64
        Density divided by the slice mass.
    cond_cdf : ndarray, shape (P0, P1, H, W)
        ``cond_cdf[..., y, x] = sum_{x' < x} (d[y, x'] + d[y, x' + 1]) / 2`` (normalised).
    marg_cdf : ndarray, shape (P0, P1, H)
        ``marg_cdf[..., y] = sum_{y' < y} (row[y'] + row[y' + 1]) / 2``, row = last cond_cdf.
    """
    d = np.asarray(density, dtype=np.float64)
    cond = np.zeros_like(d)
    cond[..., 1:] = np.cumsum(0.5 * (d[..., 1:] + d[..., :-1]), axis=-1)
    rows = cond[..., -1]
    marg = np.zeros(d.shape[:-1])
    marg[..., 1:] = np.cumsum(0.5 * (rows[..., 1:] + rows[..., :-1]), axis=-1)
    total = marg[..., -1]
    if (total <= 0).any():
        raise BRDFError("vndf: a slice has zero mass")
    norm = (1.0 / total)[..., None, None]
    return d * norm, cond * norm, marg * norm[..., 0]


@kernel(inline="always", error_model="numpy")
def _param(values, p):
    """Interval (i0, i1) and weight of ``p`` on the sorted parameter axis ``values``."""
    n = values.shape[0]
    if n == 1:
        return 0, 0, 0.0
    i = 0
    while i < n - 2 and values[i + 1] <= p:
        i += 1
    w = (p - values[i]) / (values[i + 1] - values[i])
    return i, i + 1, min(max(w, 0.0), 1.0)


@kernel(inline="always", error_model="numpy")
def _cell(ux, uy, w, h):
    """The grid cell of a point (ux, uy) in [0, 1]^2 on an h x w node grid: its corner node
    (px, py), clamped so that (px + 1, py + 1) exists, and the fractions (fx, fy) in it."""
    x = ux * (w - 1)
    y = uy * (h - 1)
    px = min(max(int(x), 0), w - 2)
    py = min(max(int(y), 0), h - 2)
    return px, py, x - px, y - py


@kernel(inline="always", error_model="numpy")
def _at4(arr, a0, a1, wa, b0, b1, wb, y, x):
    return ((1.0 - wa) * ((1.0 - wb) * arr[a0, b0, y, x] + wb * arr[a0, b1, y, x])
            + wa * ((1.0 - wb) * arr[a1, b0, y, x] + wb * arr[a1, b1, y, x]))


@kernel(inline="always", error_model="numpy")
def _at3(arr, a0, a1, wa, b0, b1, wb, y):
    return ((1.0 - wa) * ((1.0 - wb) * arr[a0, b0, y] + wb * arr[a0, b1, y])
            + wa * ((1.0 - wb) * arr[a1, b0, y] + wb * arr[a1, b1, y]))


@kernel(inline="always", error_model="numpy")
def _columns(arr, a0, a1, wa, b0, b1, wb, row, col, fy):
    """``arr`` (interpolated in both parameters) at columns ``col`` and ``col + 1``, each
    interpolated between rows ``row`` and ``row + 1`` by ``fy``."""
    v00 = _at4(arr, a0, a1, wa, b0, b1, wb, row, col)
    v10 = _at4(arr, a0, a1, wa, b0, b1, wb, row, col + 1)
    v01 = _at4(arr, a0, a1, wa, b0, b1, wb, row + 1, col)
    v11 = _at4(arr, a0, a1, wa, b0, b1, wb, row + 1, col + 1)
    return (1.0 - fy) * v00 + fy * v01, (1.0 - fy) * v10 + fy * v11


@kernel(error_model="numpy")
def _invert(data, cond, marg, a0, a1, wa, b0, b1, wb, ux, uy):
    h, w = data.shape[2], data.shape[3]
    px, py, fx, fy = _cell(ux, uy, w, h)
    c0, c1 = _columns(data, a0, a1, wa, b0, b1, wb, py, px, fy)
    sx = fx * (c0 + 0.5 * fx * (c1 - c0))
    sx += ((1.0 - fy) * _at4(cond, a0, a1, wa, b0, b1, wb, py, px)
           + fy * _at4(cond, a0, a1, wa, b0, b1, wb, py + 1, px))
    r0 = _at4(cond, a0, a1, wa, b0, b1, wb, py, w - 1)
    r1 = _at4(cond, a0, a1, wa, b0, b1, wb, py + 1, w - 1)
    sx /= max((1.0 - fy) * r0 + fy * r1, 1e-300)
    sy = fy * (r0 + 0.5 * fy * (r1 - r0)) + _at3(marg, a0, a1, wa, b0, b1, wb, py)
    return sx, sy


@kernel(error_model="numpy")
def _sample(data, cond, marg, a0, a1, wa, b0, b1, wb, sx, sy):
    h, w = data.shape[2], data.shape[3]
    sx = min(max(sx, 1.0 - ONE_MINUS_EPS), ONE_MINUS_EPS)
    sy = min(max(sy, 1.0 - ONE_MINUS_EPS), ONE_MINUS_EPS)
    row = 0  # largest row in [0, h-2] with marg(row) < sy
    while row < h - 2 and _at3(marg, a0, a1, wa, b0, b1, wb, row + 1) < sy:
        row += 1
    sy -= _at3(marg, a0, a1, wa, b0, b1, wb, row)
    r0 = _at4(cond, a0, a1, wa, b0, b1, wb, row, w - 1)
    r1 = _at4(cond, a0, a1, wa, b0, b1, wb, row + 1, w - 1)
    if abs(r0 - r1) < 1e-4 * (r0 + r1):
        fy = 2.0 * sy / (r0 + r1)
    else:
        fy = (r0 - math.sqrt(max(r0 * r0 - 2.0 * sy * (r0 - r1), 0.0))) / (r0 - r1)
    sx *= (1.0 - fy) * r0 + fy * r1
    col = 0
    while col < w - 2 and ((1.0 - fy) * _at4(cond, a0, a1, wa, b0, b1, wb, row, col + 1)
                           + fy * _at4(cond, a0, a1, wa, b0, b1, wb, row + 1, col + 1)) < sx:
        col += 1
    sx -= ((1.0 - fy) * _at4(cond, a0, a1, wa, b0, b1, wb, row, col)
           + fy * _at4(cond, a0, a1, wa, b0, b1, wb, row + 1, col))
    c0, c1 = _columns(data, a0, a1, wa, b0, b1, wb, row, col, fy)
    if abs(c0 - c1) < 1e-4 * (c0 + c1):
        fx = 2.0 * sx / (c0 + c1)
    else:
        fx = (c0 - math.sqrt(max(c0 * c0 - 2.0 * sx * (c0 - c1), 0.0))) / (c0 - c1)
    return (col + fx) / (w - 1), (row + fy) / (h - 1)


@kernel(parallel=True, error_model="numpy")
def _warp_many(data, cond, marg, p0_values, p1_values, p0, p1, u, inverse, out):
    for k in prange(u.shape[0]):
        a0, a1, wa = _param(p0_values, p0[k])
        b0, b1, wb = _param(p1_values, p1[k])
        if inverse:
            out[k, 0], out[k, 1] = _invert(data, cond, marg, a0, a1, wa, b0, b1, wb,
                                           u[k, 0], u[k, 1])
        else:
            out[k, 0], out[k, 1] = _sample(data, cond, marg, a0, a1, wa, b0, b1, wb,
                                           u[k, 0], u[k, 1])


def marginal_invert(warp, p0_values, p1_values, p0, p1, u) -> np.ndarray:
    """Inverse warp (``Marginal2D::invert``): points ``u`` (N, 2) as (x, y) in [0, 1]^2 ->
    uniform samples (N, 2), for parameters ``p0``, ``p1`` (N,) on the axes ``p*_values``.
    ``warp`` is the tuple returned by :func:`build_warp`."""
    u = np.ascontiguousarray(u, dtype=np.float64)
    out = np.empty_like(u)
    _warp_many(*warp, np.asarray(p0_values, np.float64), np.asarray(p1_values, np.float64),
               np.asarray(p0, np.float64), np.asarray(p1, np.float64), u, True, out)
    return out


def marginal_sample(warp, p0_values, p1_values, p0, p1, s) -> np.ndarray:
    """Forward warp (``Marginal2D::sample``): uniform samples ``s`` (N, 2) -> points (N, 2)."""
    s = np.ascontiguousarray(s, dtype=np.float64)
    out = np.empty_like(s)
    _warp_many(*warp, np.asarray(p0_values, np.float64), np.asarray(p1_values, np.float64),
               np.asarray(p0, np.float64), np.asarray(p1, np.float64), s, False, out)
    return out


# ------------------------------------------------------------------------------- evaluation

@kernel(inline="always", error_model="numpy")
def _bilinear(grid, ux, uy):
    h, w = grid.shape
    px, py, fx, fy = _cell(ux, uy, w, h)
    return ((1.0 - fy) * ((1.0 - fx) * grid[py, px] + fx * grid[py, px + 1])
            + fy * ((1.0 - fx) * grid[py + 1, px] + fx * grid[py + 1, px + 1]))


@kernel(parallel=True, fastmath=True, error_model="numpy")
def _rgl_kernel(theta_i, phi_i, theta_o, phi_o, vdata, vcond, vmarg, rgb, ndf, sigma,
                phi_values, theta_values, isotropic, out):
    two_pi = 2.0 * math.pi
    h, w = rgb.shape[3], rgb.shape[4]
    for k in prange(theta_i.shape[0]):
        ti = theta_i[k]
        to = theta_o[k]
        if not (ti < HALF_PI and to < HALF_PI and ti >= 0.0 and to >= 0.0):
            out[0, k] = 0.0
            out[1, k] = 0.0
            out[2, k] = 0.0
            continue
        ix = math.sin(ti) * math.cos(phi_i[k])
        iy = math.sin(ti) * math.sin(phi_i[k])
        iz = math.cos(ti)
        mx = ix + math.sin(to) * math.cos(phi_o[k])
        my = iy + math.sin(to) * math.sin(phi_o[k])
        mz = iz + math.cos(to)
        inv = 1.0 / math.sqrt(mx * mx + my * my + mz * mz)
        mx *= inv
        my *= inv
        mz *= inv
        p_i = math.atan2(iy, ix)
        t_i = math.atan2(math.sqrt(ix * ix + iy * iy), iz)
        t_m = math.atan2(math.sqrt(mx * mx + my * my), mz)
        p_m = math.atan2(my, mx)
        ui_x = math.sqrt(t_i / HALF_PI)
        ui_y = (p_i + math.pi) / two_pi
        um_x = math.sqrt(t_m / HALF_PI)
        um_y = ((p_m - p_i) if isotropic else p_m) + math.pi
        um_y = um_y / two_pi
        um_y -= math.floor(um_y)
        a0, a1, wa = _param(phi_values, p_i)
        b0, b1, wb = _param(theta_values, t_i)
        sx, sy = _invert(vdata, vcond, vmarg, a0, a1, wa, b0, b1, wb, um_x, um_y)
        scale = _bilinear(ndf, um_x, um_y) / (4.0 * max(_bilinear(sigma, ui_x, ui_y), 1e-30))
        x = sx * (w - 1)
        y = sy * (h - 1)
        px = min(max(int(x), 0), w - 2)
        py = min(max(int(y), 0), h - 2)
        fx = x - px
        fy = y - py
        for c in range(3):
            v = 0.0
            for ia in range(2):
                fa = wa if ia else 1.0 - wa
                aa = a1 if ia else a0
                for ib in range(2):
                    fb = fa * (wb if ib else 1.0 - wb)
                    bb = b1 if ib else b0
                    v += fb * ((1.0 - fy) * ((1.0 - fx) * rgb[aa, bb, c, py, px]
                                             + fx * rgb[aa, bb, c, py, px + 1])
                               + fy * ((1.0 - fx) * rgb[aa, bb, c, py + 1, px]
                                       + fx * rgb[aa, bb, c, py + 1, px + 1]))
            out[c, k] = max(v, 0.0) * scale


class RGLBRDF(MeasuredBRDF):
    """A BRDF from an RGL RGB ``.bsdf`` tensor file (see the module docstring)."""

    def __init__(self, fields: dict, filename: str, data: bytes):
        desc = bytes(np.asarray(fields["description"], dtype=np.uint8)).decode("utf-8",
                                                                              "replace")
        self.theta_values = np.asarray(fields["theta_i"], dtype=np.float64)
        self.phi_values = np.asarray(fields["phi_i"], dtype=np.float64)
        self.isotropic = self.phi_values.shape[0] <= 2
        self.isotropy_basis = "metadata"
        self.warp = build_warp(fields["vndf"])
        self.rgb = np.ascontiguousarray(fields["rgb"], dtype=np.float64)
        self.ndf = np.ascontiguousarray(fields["ndf"], dtype=np.float64)
        self.sigma = np.ascontiguousarray(fields["sigma"], dtype=np.float64)
        super().__init__("rgl", filename, data,
                         {"description": desc, "isotropic": self.isotropic,
                          "jacobian": int(np.asarray(fields["jacobian"]).ravel()[0])})

    def evaluate_planar(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        ti, pi_, to, po = prepare_angles(theta_i, phi_i, theta_o, phi_o)
        planar = np.empty((3, ti.shape[0]), dtype=np.float32)
        _rgl_kernel(ti, pi_, to, po, *self.warp, self.rgb, self.ndf, self.sigma,
                    self.phi_values, self.theta_values, self.isotropic, planar)
        return planar


_REQUIRED = ("theta_i", "phi_i", "ndf", "sigma", "vndf", "luminance", "rgb", "jacobian",
             "description")


def parse_rgl_bytes(data: bytes, filename: str) -> RGLBRDF:
    """Validate an RGL RGB tensor file (fields, dtypes, shapes, values) and build the BRDF.

    Raises
    ------
    BRDFError
        Container errors (see :func:`parse_tensor`), spectral-only file, missing field, wrong
        dtype/shape, NaN/Inf, negative densities, unsupported azimuthal reduction.
    """
    fields = parse_tensor(data, filename)
    if "rgb" not in fields and "spectra" in fields:
        raise BRDFError(f"{filename}: spectral RGL file (field 'spectra'); only RGB files "
                        "(*_rgb.bsdf, field 'rgb') are supported")
    for name in _REQUIRED:
        if name not in fields:
            raise BRDFError(f"{filename}: RGL file lacks field {name!r}")
    f32 = {"theta_i": 1, "phi_i": 1, "ndf": 2, "sigma": 2, "vndf": 4, "luminance": 4, "rgb": 5}
    for name, ndim in f32.items():
        arr = fields[name]
        if arr.dtype != np.float32 or arr.ndim != ndim:
            raise BRDFError(f"{filename}: RGL field {name!r} must be float32 with {ndim} "
                            f"dimensions, got {arr.dtype} {arr.shape}")
        check_finite(arr, f"{filename}: RGL field {name!r}")
    n_phi, n_theta = fields["phi_i"].shape[0], fields["theta_i"].shape[0]
    vndf, rgb = fields["vndf"], fields["rgb"]
    if vndf.shape[:2] != (n_phi, n_theta) or rgb.shape[:3] != (n_phi, n_theta, 3) \
            or rgb.shape[3:] != vndf.shape[2:] or fields["luminance"].shape != vndf.shape:
        raise BRDFError(f"{filename}: RGL field shapes inconsistent: phi_i {n_phi}, theta_i "
                        f"{n_theta}, vndf {vndf.shape}, luminance {fields['luminance'].shape}, "
                        f"rgb {rgb.shape}")
    for name in ("ndf", "sigma", "vndf"):
        if min(fields[name].shape[-2:]) < 2:
            raise BRDFError(f"{filename}: RGL field {name!r} needs >= 2 samples per axis")
        if (fields[name] < 0).any():
            raise BRDFError(f"{filename}: RGL field {name!r} has negative values")
    if fields["jacobian"].shape != (1,) or fields["jacobian"].dtype != np.uint8:
        raise BRDFError(f"{filename}: RGL field 'jacobian' must be uint8[1]")
    if n_phi > 2:
        phi = fields["phi_i"]
        reduction = int(np.rint(2 * np.pi / (phi[-1] - phi[0])))
        if reduction != 1:
            raise BRDFError(f"{filename}: RGL azimuthal reduction {reduction} not supported "
                            "(only full-circle phi_i, as in powitacq_rgb)")
    try:
        return RGLBRDF(fields, filename, data)
    except BRDFError as exc:
        raise BRDFError(f"{filename}: RGL field {exc}") from None


def read_rgl(path) -> RGLBRDF:
    """Read an RGL RGB ``.bsdf`` file; see :func:`parse_rgl_bytes`."""
    path = Path(path)
    return parse_rgl_bytes(path.read_bytes(), path.name)


# ------------------------------------------------------------------------------- synthetic

def _u2dir(ux, uy):
    theta = ux**2 * HALF_PI
    phi = (2 * uy - 1) * np.pi
    return theta, phi


def tabulate_microfacet_rgl(path, brdf, alpha_x: float, alpha_y: float, n_theta_i: int = 12,
                            n_phi_i: int = 1, res: int = 32, ndf_res: int = 64,
                            description: str = "synthetic GGX tabulation") -> None:
    """Write an RGL RGB tensor file that tabulates ``brdf`` with a GGX microfacet warp.

    ``ndf`` is the anisotropic GGX ``D(m)`` (Walter et al. 2007) on the ``u_m`` grid, ``sigma``
    the projected area ``cos(theta_i) (1 + Lambda(omega_i))`` on the ``u_i`` grid, ``vndf`` the
    visible-normal density ``G1(omega_i) max(0, omega_i.m) D(m) / cos(theta_i)`` times the
    ``u -> omega`` Jacobian ``2 pi^2 u_x sin(theta_m)``, per ``(phi_i, theta_i)`` node; ``rgb``
    at the warped sample ``s`` holds ``f_r(omega_i, omega_o) 4 sigma / D(m)`` with
    ``u_m = vndf.sample(s)`` and ``omega_o`` the reflection of ``omega_i`` about ``m``, so that
    the evaluation rule returns ``f_r`` up to interpolation error.

    Parameters
    ----------
    path : str or Path
    brdf : BRDF
        Material to tabulate (for a faithful warp, a GGX-like lobe of the given roughness).
    alpha_x, alpha_y : float
        GGX roughness of the warp.
    n_theta_i : int
        Number of theta_i nodes (uniform in ``u = sqrt(2 theta / pi)`` up to 85 deg).
    n_phi_i : int
        1 for an isotropic file, else the number of phi_i nodes on ``[-pi, pi]``.
    res, ndf_res : int
        Resolution of the vndf/rgb slices and of the ndf/sigma grids.
    """
    ax2, ay2 = alpha_x**2, alpha_y**2

    def ndf(theta, phi):
        m = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
        q = m[0] ** 2 / ax2 + m[1] ** 2 / ay2 + m[2] ** 2
        return 1 / (np.pi * alpha_x * alpha_y * q * q), m

    def lam(theta, phi):
        t2 = np.tan(theta) ** 2
        return 0.5 * (np.sqrt(1 + (np.cos(phi) ** 2 * ax2 + np.sin(phi) ** 2 * ay2) * t2) - 1)

    isotropic = n_phi_i <= 1
    u_theta_max = math.sqrt(math.radians(85.0) / HALF_PI)
    theta_nodes = (np.linspace(0, u_theta_max, n_theta_i) ** 2 * HALF_PI).astype(np.float32)
    phi_nodes = (np.zeros(1) if isotropic else np.linspace(-np.pi, np.pi, n_phi_i)
                 ).astype(np.float32)

    g = np.linspace(0, 1, ndf_res)
    uy, ux = np.meshgrid(g, g, indexing="ij")  # rows = phi-u, columns = theta-u
    t_m, p_m = _u2dir(ux, uy)
    ndf_grid = ndf(t_m, p_m)[0].astype(np.float32)
    sigma_grid = (np.cos(t_m) * (1 + lam(t_m, p_m))).astype(np.float32)

    s = np.linspace(0, 1, res)
    sy, sx = (a.ravel() for a in np.meshgrid(s, s, indexing="ij"))
    ug = np.linspace(0, 1, res)
    vy, vx = np.meshgrid(ug, ug, indexing="ij")
    vt, vp = _u2dir(vx, vy)
    vndf = np.zeros((len(phi_nodes), n_theta_i, res, res))
    rgb = np.zeros((len(phi_nodes), n_theta_i, 3, res, res))
    for a, phi_i in enumerate(phi_nodes.astype(np.float64)):
        for b, theta_i in enumerate(theta_nodes.astype(np.float64)):
            wi = np.array([np.sin(theta_i) * np.cos(phi_i), np.sin(theta_i) * np.sin(phi_i),
                           np.cos(theta_i)])
            phi_m = vp + phi_i if isotropic else vp
            d, m = ndf(vt, phi_m)
            dots = np.maximum(np.tensordot(wi, m, axes=1), 0)
            jac = 2 * np.pi**2 * vx * np.sin(vt)
            dens = dots * d / (1 + lam(theta_i, phi_i)) / max(np.cos(theta_i), 1e-6) * jac
            vndf[a, b] = dens + 1e-6 * dens.max()  # keep every cell reachable by the warp
            warp = build_warp(vndf[a:a + 1, b:b + 1].astype(np.float32))
            um = marginal_sample(warp, [0.0], [0.0], np.zeros(sx.size), np.zeros(sx.size),
                                 np.stack([sx, sy], axis=1))
            t_s, p_s = _u2dir(um[:, 0], um[:, 1])
            if isotropic:
                p_s = p_s + phi_i
            d_s, m_s = ndf(t_s, p_s)
            cos_im = np.tensordot(wi, m_s, axes=1)
            wo = 2 * cos_im * m_s - wi[:, None]
            t_o = np.arccos(np.clip(wo[2], -1, 1))
            p_o = np.arctan2(wo[1], wo[0])
            f = brdf.evaluate(np.full(sx.size, theta_i), np.full(sx.size, phi_i), t_o,
                              p_o).astype(np.float64)
            sig = np.cos(theta_i) * (1 + lam(theta_i, phi_i))
            ok = (cos_im > 0) & (wo[2] > 0)
            vals = np.where(ok[:, None], f * 4 * sig / np.maximum(d_s, 1e-30)[:, None], 0.0)
            rgb[a, b] = vals.T.reshape(3, res, res)
    luminance = (0.2126 * rgb[:, :, 0] + 0.7152 * rgb[:, :, 1] + 0.0722 * rgb[:, :, 2])
    fields = {
        "description": np.frombuffer(description.encode(), dtype=np.uint8),
        "jacobian": np.array([1], dtype=np.uint8),
        "theta_i": theta_nodes, "phi_i": phi_nodes,
        "ndf": ndf_grid, "sigma": sigma_grid,
        "vndf": vndf.astype(np.float32),
        "luminance": np.maximum(luminance, 0).astype(np.float32),
        "rgb": rgb.astype(np.float32),
    }
    write_tensor(path, fields)
