"""brdfdiff tabulated BRDF grid, HDF5 (``format = "brdfdiff-grid"``, schema_version 1).

Datasets: ``theta_i`` (n_ti,), ``phi_i`` (n_pi,), ``theta_v`` (n_tv,), ``phi_v`` (n_pv,) float64
radians; ``rgb`` (n_ti, n_pi, n_tv, n_pv, 3) float32 linear RGB ``f_r`` in 1/sr. File attrs:
``schema_version`` (int 1), ``format`` ("brdfdiff-grid"), ``generator``, ``description``.
Theta axes are uniformly spaced within ``[0, pi/2]`` with at least 2 samples; phi axes are
``phi0 + k 2 pi / n`` (uniform, periodic). Evaluation: quadrilinear interpolation, phi wraps,
theta outside an axis is clamped to its end samples; 0 below the horizon.
Full description: ``tables/BRDF_FORMAT.md``.

Missing measurements: schema version 1 cannot hold any.  ``rgb`` covers the whole grid, and NaN,
Inf and negative values are rejected when the file is read, so a grid BRDF has no
``missing_samples`` and never leaves a pixel out (README, "Missing measurements").
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import h5py
import numpy as np

from ..base import BRDF, BRDFError, prepare_angles
from ..isotropy import rotation_test, table_is_isotropic
from .common import MeasuredBRDF, atomic_writer, check_finite, tabulate
from .interp import grid4_kernel

__all__ = ["GRID_FORMAT", "GRID_SCHEMA_VERSION", "GridBRDF", "read_grid", "parse_grid_bytes",
           "write_grid", "default_theta_axis", "default_phi_axis"]

GRID_FORMAT = "brdfdiff-grid"
GRID_SCHEMA_VERSION = 1
AXES = ("theta_i", "phi_i", "theta_v", "phi_v")


def default_theta_axis(n: int = 16) -> np.ndarray:
    """Cell-centred theta samples ``(k + 0.5) (pi/2) / n``, shape (n,), radians."""
    return (np.arange(n) + 0.5) * (0.5 * math.pi / n)


def default_phi_axis(n: int = 48) -> np.ndarray:
    """Periodic phi samples ``k 2 pi / n``, shape (n,), radians."""
    return np.arange(n) * (2.0 * math.pi / n)


def _check_axis(name: str, axis: np.ndarray, where: str) -> tuple[float, float]:
    """Return (origin, step) of a valid axis or raise BRDFError."""
    if axis.ndim != 1 or axis.shape[0] < 2:
        raise BRDFError(f"{where}: dataset {name!r} must be 1-D with >= 2 samples, "
                        f"got shape {axis.shape}")
    check_finite(axis, f"{where}: dataset {name!r}")
    steps = np.diff(axis)
    step = float(steps.mean())
    if step <= 0 or np.abs(steps - step).max() > 1e-6 * max(abs(step), 1e-12):
        raise BRDFError(f"{where}: dataset {name!r} must be strictly increasing and uniformly "
                        "spaced")
    if name.startswith("theta"):
        if axis[0] < -1e-9 or axis[-1] > 0.5 * math.pi + 1e-9:
            raise BRDFError(f"{where}: dataset {name!r} must lie in [0, pi/2] radians, got "
                            f"[{axis[0]:.6g}, {axis[-1]:.6g}]")
    elif abs(step * axis.shape[0] - 2 * math.pi) > 1e-6:
        raise BRDFError(f"{where}: dataset {name!r} must be periodic: step x n = 2 pi, got "
                        f"{step * axis.shape[0]:.6g} rad")
    return float(axis[0]), step


class GridBRDF(MeasuredBRDF):
    """A BRDF tabulated on a regular 4-D grid (see the module docstring)."""

    def __init__(self, axes: dict, rgb: np.ndarray, filename: str, data: bytes, attrs: dict):
        super().__init__(GRID_FORMAT, filename, data,
                         {"shape": list(rgb.shape[:4]),
                          "generator": attrs.get("generator", ""),
                          "description": attrs.get("description", "")})
        self.axes = axes
        self.origins = {k: float(v[0]) for k, v in axes.items()}
        self.steps = {k: float(v[1] - v[0]) for k, v in axes.items()}
        self.table = np.ascontiguousarray(rgb, dtype=np.float32)
        pi_axis, pv_axis = axes["phi_i"], axes["phi_v"]
        if len(pi_axis) == len(pv_axis) and abs(float(pi_axis[0]) - float(pv_axis[0])) < 1e-9:
            # one periodic azimuth grid for both: a joint shift by one node is a turn
            self.isotropic = table_is_isotropic(self.table, (1, 3))
            self.isotropy_basis = "content"
        else:
            self.isotropic = rotation_test(self.evaluate).isotropic
            self.isotropy_basis = "rotation test"

    def evaluate_planar(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        ti, pi_, to, po = prepare_angles(theta_i, phi_i, theta_o, phi_o)
        planar = np.empty((3, ti.shape[0]), dtype=np.float32)
        o, s = self.origins, self.steps
        grid4_kernel(ti, pi_, to, po, self.table, o["theta_i"], s["theta_i"], o["phi_i"],
                     o["theta_v"], s["theta_v"], o["phi_v"], False, planar)
        return planar


def _attr_str(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def parse_grid_bytes(data: bytes, filename: str) -> GridBRDF:
    """Validate a brdfdiff HDF5 grid given as bytes and build a :class:`GridBRDF`.

    Raises
    ------
    BRDFError
        Not HDF5, wrong ``format``/``schema_version`` attribute, missing dataset, bad axis,
        wrong ``rgb`` shape, NaN/Inf or negative values.
    """
    try:
        fh = h5py.File(io.BytesIO(data), "r")
    except OSError as exc:
        raise BRDFError(f"{filename}: not a readable HDF5 file ({exc})") from None
    with fh:
        attrs = {k: fh.attrs[k] for k in fh.attrs}
        fmt = _attr_str(attrs.get("format", ""))
        if fmt != GRID_FORMAT:
            raise BRDFError(f"{filename}: attribute 'format' is {fmt!r}, expected "
                            f"{GRID_FORMAT!r}")
        version = attrs.get("schema_version")
        if version is None or int(version) != GRID_SCHEMA_VERSION:
            raise BRDFError(f"{filename}: attribute 'schema_version' is {_attr_str(version)}, "
                            f"this reader supports {GRID_SCHEMA_VERSION}")
        axes = {}
        for name in AXES + ("rgb",):
            if name not in fh or not isinstance(fh[name], h5py.Dataset):
                raise BRDFError(f"{filename}: missing dataset {name!r}")
        for name in AXES:
            axes[name] = np.asarray(fh[name][()], dtype=np.float64)
            _check_axis(name, axes[name], filename)
        rgb = fh["rgb"]
        expected = tuple(axes[n].shape[0] for n in AXES) + (3,)
        if rgb.shape != expected:
            raise BRDFError(f"{filename}: dataset 'rgb' has shape {rgb.shape}, expected "
                            f"{expected} from the axes")
        values = np.asarray(rgb[()], dtype=np.float32)
    check_finite(values, f"{filename}: dataset 'rgb'")
    if (values < 0).any():
        raise BRDFError(f"{filename}: dataset 'rgb' has {int((values < 0).sum())} negative "
                        "values (BRDF values must be >= 0)")
    attrs_str = {k: _attr_str(v) for k, v in attrs.items()}
    return GridBRDF(axes, values, filename, data, attrs_str)


def read_grid(path) -> GridBRDF:
    """Read a brdfdiff HDF5 grid file; see :func:`parse_grid_bytes`."""
    path = Path(path)
    return parse_grid_bytes(path.read_bytes(), path.name)


def write_grid(path, brdf: BRDF, theta_i=None, phi_i=None, theta_v=None, phi_v=None,
               description: str = "", generator: str = "brdfdiff brdfdiff.brdf") -> None:
    """Tabulate ``brdf`` on a grid and write a brdfdiff HDF5 grid file atomically.

    Parameters
    ----------
    path : str or Path
    brdf : BRDF
    theta_i, theta_v : array_like, optional
        Theta axes in radians (uniform, within [0, pi/2]); default
        :func:`default_theta_axis` ``(16)``.
    phi_i, phi_v : array_like, optional
        Phi axes (``phi0 + k 2 pi/n``); default :func:`default_phi_axis` ``(48)``.
    description, generator : str
        Stored as file attributes.
    """
    axes = {"theta_i": default_theta_axis() if theta_i is None else theta_i,
            "phi_i": default_phi_axis() if phi_i is None else phi_i,
            "theta_v": default_theta_axis() if theta_v is None else theta_v,
            "phi_v": default_phi_axis() if phi_v is None else phi_v}
    axes = {k: np.asarray(v, dtype=np.float64) for k, v in axes.items()}
    for name in AXES:
        _check_axis(name, axes[name], Path(path).name)
    rgb = tabulate(brdf, axes["theta_i"], axes["phi_i"], axes["theta_v"], axes["phi_v"])
    check_finite(rgb, f"{Path(path).name}: tabulated values")
    with atomic_writer(path) as tmp, h5py.File(tmp, "w") as fh:
        fh.attrs["schema_version"] = GRID_SCHEMA_VERSION
        fh.attrs["format"] = GRID_FORMAT
        fh.attrs["generator"] = generator
        fh.attrs["description"] = description
        for name in AXES:
            ds = fh.create_dataset(name, data=axes[name])
            ds.attrs["unit"] = "rad"
        ds = fh.create_dataset("rgb", data=rgb.astype(np.float32))
        ds.attrs["unit"] = "1/sr"
