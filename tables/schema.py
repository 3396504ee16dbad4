"""HDF5 direction-table files: write (atomically), read, validate, summarise.

The schema is a public contract documented in ``tables/FORMAT.md``; bump
:data:`SCHEMA_VERSION` on any incompatible change.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.atomic import commit, temp_path
from brdfdiff.notebook.tables import table_html
from brdfdiff.precompute.coverage import N_ISO_CELLS, lit_iso_histogram
from brdfdiff.precompute.render import RENDERER_VERSION
from brdfdiff.reprs import ShortRepr, block, num, percent
from brdfdiff.tables.direction_table import DirectionTable
from brdfdiff.tables.naming import recipe_digest

__all__ = [
    "SCHEMA_VERSION",
    "TableError",
    "LoadedTable",
    "write_table",
    "read_table",
    "table_info",
    "content_digest",
    "atomic_path",
]

SCHEMA_VERSION = 1
GENERATOR = "brdfdiff.precompute"

_ANGLE_DATASETS = ("theta_i", "phi_i", "theta_v", "phi_v")
_REQUIRED_2D = _ANGLE_DATASETS + ("mask", "light_distance")
_REQUIRED_3D = ("position", "normal", "tangent")
_REQUIRED_ATTRS = (
    "schema_version", "surface", "surface_params", "camera", "light", "width", "height",
    "tangent_field", "coverage_4d", "dark_fraction", "generator",
)


class TableError(InvalidInput):
    """A direction table file is missing, unreadable or does not follow the schema."""


def lit_pixel_count(data: dict) -> int | None:
    """The number of lit pixels (mask value 1) of table arrays, or None without a mask."""
    mask = data.get("mask") if isinstance(data, dict) else None
    return None if mask is None else int(np.count_nonzero(np.asarray(mask) == 1))


def short_table_repr(kind: str, table, lit: int | None, size: str, rows=()) -> str:
    """The short text form of a table or a stack (:class:`LoadedTable`, ``StackTable``).

    Parameters
    ----------
    kind : str
        Class name shown first.
    table
        Has ``name``, ``attrs``, ``path`` and ``digest``.
    lit : int or None
        Lit pixels (all views of a stack).
    size : str
        ``"160x120"`` or ``"2 views of 160x120"``.
    rows : sequence of str
        More lines after the coverage line (per-view figures of a stack).

    Returns
    -------
    str
        At most 10 lines (:func:`brdfdiff.reprs.block`).
    """
    a = table.attrs
    lit_text = "" if lit is None else f", {lit:,} lit pixels"
    head = f"{kind} {table.name}: {size}, surface {a.get('surface', '?')}{lit_text}"
    cover = [f"{k} {percent(a[k])}" for k in ("coverage_4d", "coverage_iso") if k in a]
    if "dark_fraction" in a:
        cover.append(f"dark_fraction {num(a['dark_fraction'])}")
    body = ["  ".join(cover)] if cover else []
    body += list(rows)
    body += [f"path {table.path}", f"content digest {str(table.digest)[:16]}…"]
    return block(head, body, "more")


@dataclass(repr=False)
class LoadedTable(ShortRepr):
    """A direction table read from disk: datasets (numpy arrays) and attributes (decoded).

    ``repr()`` is a short summary (name, size, surface, coverage, lit pixels); the full
    attributes are :attr:`attrs` and the HTML display (:func:`brdfdiff.notebook.tables.table_html`).
    """

    path: Path
    data: dict
    attrs: dict
    digest: str

    @property
    def name(self) -> str:
        return str(self.attrs.get("name", self.path.stem))

    @property
    def width(self) -> int:
        return int(self.attrs["width"])

    @property
    def height(self) -> int:
        return int(self.attrs["height"])

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]

    def __repr__(self) -> str:
        """Name, size, surface, ``coverage_4d`` / ``coverage_iso``, lit pixels, path (at most
        10 lines)."""
        return short_table_repr("LoadedTable", self, lit_pixel_count(self.data),
                                f"{self.attrs.get('width', '?')}x{self.attrs.get('height', '?')}")

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.notebook.tables.table_html`)."""
        return table_html(self)


def _lit_iso_histogram(data: dict) -> np.ndarray:
    """The (13, 13, 13) isotropic-domain histogram of the lit pixels of table arrays."""
    return lit_iso_histogram(*(data[k] for k in _ANGLE_DATASETS), data["mask"])


def _iso_of(table) -> np.ndarray:
    """A built table's isotropic histogram (computed from its image if it has none)."""
    if getattr(table, "iso_histogram", None) is not None:
        return table.iso_histogram
    img = table.image
    return _lit_iso_histogram({k: getattr(img, k) for k in _ANGLE_DATASETS + ("mask",)})


def atomic_path(final: Path) -> Path:
    """A fresh temporary file beside ``final`` (:func:`brdfdiff.infra.atomic.temp_path`);
    move it into place with :func:`brdfdiff.infra.atomic.commit`."""
    return temp_path(final)


def content_digest(data: dict) -> str:
    """SHA-256 over the canonical bytes of the angle datasets and the mask (hex).

    Independent of HDF5 layout, compression and attribute order, so two builds of the same
    recipe have the same digest exactly when their per-pixel directions are identical.
    """
    h = hashlib.sha256()
    for key in _ANGLE_DATASETS + ("mask",):
        arr = np.ascontiguousarray(data[key])
        h.update(key.encode())
        h.update(str(arr.dtype).encode())
        h.update(str(arr.shape).encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def write_table(path: str | os.PathLike, table: DirectionTable, compression: str | None = "lzf"):
    """Write ``table`` to ``path`` atomically (temporary file in the same directory, then rename).

    Raises
    ------
    TableError
        When the directory does not exist or is not writable (nothing is left behind).
    """
    final = Path(path)
    if not final.parent.is_dir():
        raise TableError(f"{final}: output directory {final.parent} does not exist")
    try:
        tmp = atomic_path(final)
    except OSError as exc:
        raise TableError(f"{final}: cannot write to {final.parent}: {exc.strerror}") from None
    img = table.image
    try:
        with h5py.File(tmp, "w") as f:
            kw = {"compression": compression} if compression else {}
            for key in _ANGLE_DATASETS:
                f.create_dataset(key, data=getattr(img, key).astype(np.float32), **kw)
            f.create_dataset("mask", data=img.mask.astype(np.uint8), **kw)
            f.create_dataset("light_distance", data=img.light_distance.astype(np.float32), **kw)
            for key in _REQUIRED_3D:
                f.create_dataset(key, data=getattr(img, key).astype(np.float32), **kw)
            f.create_dataset("onion_histogram", data=table.onion_histogram.astype(np.uint32), **kw)
            f.create_dataset(
                "half_diff_histogram", data=table.half_diff_histogram.astype(np.uint32), **kw
            )
            iso = _iso_of(table)
            f.create_dataset("iso_histogram", data=iso.astype(np.uint32), **kw)
            recipe = table.recipe
            a = f.attrs
            a["schema_version"] = SCHEMA_VERSION
            a["name"] = recipe.name
            a["surface"] = recipe.surface
            a["surface_params"] = json.dumps(table.surface_params, sort_keys=True)
            a["scene"] = json.dumps(recipe.scene.to_json(), sort_keys=True)
            a["camera"] = json.dumps(table.camera, sort_keys=True)
            a["light"] = json.dumps(table.light, sort_keys=True)
            a["width"] = table.width
            a["height"] = table.height
            a["tangent_field"] = recipe.tangent_field
            a["tangent_field_construction"] = (
                "reference direction (radial e_r, azimuthal e_phi, world +x, or for swirl e_r "
                "turned about z by pi sin(2 pi 20 x) sin(2 pi 20 y)) projected orthogonally "
                "onto the tangent plane: t ~ a - (a.n) n; world +x at the pole"
            )
            a["local_frame"] = "z = normal, x = tangent, y = normal x tangent; theta from z, " \
                "phi = atan2(y, x) in [0, 2pi)"
            a["mask_values"] = "0 background, 1 lit, 2 shadowed by the surface, 3 facing away"
            a["coverage_4d"] = table.coverage_4d
            a["coverage_iso"] = float(np.count_nonzero(iso)) / N_ISO_CELLS
            a["dark_fraction"] = table.dark_fraction
            a["coverage_rule"] = (
                "onion slice beta = asin(x), alpha = atan2(y, z); 13 bins per axis centred on "
                "-90, -75, ..., 90 deg, bin = round((deg + 90) / 15); over lit pixels; "
                "onion_histogram indexed [beta_i, alpha_i, beta_v, alpha_v]"
            )
            a["coverage_iso_rule"] = (
                "isotropic domain: theta_i, theta_o in 13 equal bins of [0, 90] deg and "
                "|phi_i - phi_o| wrapped to [0, 180] in 13 equal bins, bin = min(floor(angle / "
                "width), 12); folded lo = min, hi = max of the theta bins; 1183 cells; over lit "
                "pixels; iso_histogram indexed [theta_lo, theta_hi, dphi]"
            )
            a["generator"] = GENERATOR
            a["renderer_version"] = RENDERER_VERSION
            a["recipe"] = json.dumps(recipe.to_json(), sort_keys=True)
            a["recipe_digest"] = recipe_digest(recipe)
            a["content_digest"] = content_digest(
                {k: getattr(img, k) for k in _ANGLE_DATASETS} | {"mask": img.mask}
            )
        commit(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return final


def _decode(value):
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, np.generic):
        value = value.item()
    return value


#: Attributes stored as JSON text (decoded on reading).
_JSON_ATTRS = ("surface_params", "camera", "light", "scene", "recipe")


def open_h5(path: Path, what: str = "table"):
    """An HDF5 file open for reading, or :class:`TableError` naming the file."""
    if not path.is_file():
        raise TableError(f"{path}: no such {what} file")
    try:
        return h5py.File(path, "r")
    except OSError:
        raise TableError(f"{path}: not an HDF5 file") from None


def decode_attrs(raw, where: str) -> dict:
    """The attributes of a table (or a stack's view group): strings decoded, numpy scalars as
    Python values, the JSON attributes parsed (:class:`TableError` naming ``where``)."""
    attrs = {k: _decode(v) for k, v in raw.items()}
    for key in _JSON_ATTRS:
        if key in attrs:
            try:
                attrs[key] = json.loads(attrs[key])
            except (TypeError, json.JSONDecodeError):
                raise TableError(f"{where}: attribute {key} is not valid JSON") from None
    return attrs


def read_table(path: str | os.PathLike, load_geometry: bool = True) -> LoadedTable:
    """Read and validate a direction table.

    Parameters
    ----------
    path : path-like
        HDF5 file.
    load_geometry : bool
        Also load ``position``, ``normal`` and ``tangent`` (H, W, 3).

    Raises
    ------
    TableError
        Missing file, not HDF5, missing dataset/attribute, or inconsistent shapes.
    """
    p = Path(path)
    with open_h5(p) as f:
        missing = [k for k in _REQUIRED_2D + _REQUIRED_3D if k not in f]
        if missing:
            raise TableError(f"{p}: missing dataset(s) {', '.join(missing)}")
        missing = [k for k in _REQUIRED_ATTRS if k not in f.attrs]
        if missing:
            raise TableError(f"{p}: missing attribute(s) {', '.join(missing)}")
        attrs = decode_attrs(f.attrs, str(p))
        if int(attrs["schema_version"]) > SCHEMA_VERSION:
            raise TableError(
                f"{p}: schema_version {attrs['schema_version']} is newer than this brdfdiff "
                f"({SCHEMA_VERSION})"
            )
        shape = (int(attrs["height"]), int(attrs["width"]))
        keys = list(_REQUIRED_2D) + (list(_REQUIRED_3D) if load_geometry else [])
        for extra in ("onion_histogram", "half_diff_histogram", "iso_histogram"):
            if extra in f:
                keys.append(extra)
        data = {k: f[k][()] for k in keys}
    if "iso_histogram" not in data:  # written before the isotropic domain was recorded
        data["iso_histogram"] = _lit_iso_histogram(data).astype(np.uint32)
    if "coverage_iso" not in attrs:
        attrs["coverage_iso"] = float(np.count_nonzero(data["iso_histogram"])) / N_ISO_CELLS
    for k in _REQUIRED_2D:
        if data[k].shape != shape:
            raise TableError(f"{p}: dataset {k} has shape {data[k].shape}, expected {shape}")
    if load_geometry:
        for k in _REQUIRED_3D:
            if data[k].shape != shape + (3,):
                raise TableError(f"{p}: dataset {k} has shape {data[k].shape}, expected "
                                 f"{shape + (3,)}")
    return LoadedTable(path=p, data=data, attrs=attrs, digest=content_digest(data))


def table_info(path: str | os.PathLike) -> dict:
    """JSON-able summary: surface, size, coverage, dark fraction and every convention."""
    t = read_table(path, load_geometry=False)
    a = t.attrs
    mask = t.data["mask"]
    return {
        "file": str(t.path),
        "name": t.name,
        "schema_version": int(a["schema_version"]),
        "surface": a["surface"],
        "surface_params": a["surface_params"],
        "width": t.width,
        "height": t.height,
        "coverage_4d": float(a["coverage_4d"]),
        "coverage_iso": float(a["coverage_iso"]),
        "dark_fraction": float(a["dark_fraction"]),
        "pixels": {
            "background": int(np.count_nonzero(mask == 0)),
            "lit": int(np.count_nonzero(mask == 1)),
            "shadowed": int(np.count_nonzero(mask == 2)),
            "facing_away": int(np.count_nonzero(mask == 3)),
        },
        "camera": a["camera"],
        "light": a["light"],
        "scene": a.get("scene"),
        "tangent_field": a["tangent_field"],
        "conventions": {
            k: a[k]
            for k in ("tangent_field_construction", "local_frame", "mask_values", "coverage_rule")
            if k in a
        },
        "generator": a["generator"],
        "content_digest": t.digest,
        "recipe_digest": a.get("recipe_digest") or recipe_digest(a["recipe"]),
    }
