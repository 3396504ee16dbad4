"""The stacked-table file format (``tables/FORMAT.md``, "Stacked tables"), read and written here
and nowhere else, plus the readers that accept either a single table or a stack.

A stack is one HDF5 file with one group ``view{k}`` per view holding exactly the datasets and
attributes of a single table (:mod:`brdfdiff.tables.schema`), and root attributes
``stack_size``, ``coverage_4d_union`` and friends.  I/O module.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import h5py
import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.atomic import atomic_path, commit
from brdfdiff.notebook.tables import table_html
from brdfdiff.precompute.coverage import N_ISO_CELLS, N_NODES
from brdfdiff.reprs import ShortRepr, percent
from brdfdiff.tables.direction_table import DirectionTable
from brdfdiff.tables.naming import recipe_digest
from brdfdiff.tables.schema import (
    _REQUIRED_2D,
    _REQUIRED_3D,
    GENERATOR,
    RENDERER_VERSION,
    SCHEMA_VERSION,
    LoadedTable,
    TableError,
    _decode,
    _iso_of,
    _lit_iso_histogram,
    content_digest,
    decode_attrs,
    lit_pixel_count,
    open_h5,
    read_table,
    short_table_repr,
    write_table,
)
from brdfdiff.tables.schema import atomic_path as _temp_path

__all__ = [
    "STACK_SCHEMA_VERSION",
    "stack_coverage",
    "write_stack",
    "read_stack",
    "StackTable",
    "read_stack_table",
    "is_stack_file",
    "read_any_table",
    "stack_info",
    "write_direction_csv",
]

STACK_SCHEMA_VERSION = 1
N_BINS = N_NODES ** 4


def union_count(bins: list[np.ndarray]) -> int:
    return int(np.unique(np.concatenate(bins)).size) if bins else 0


def stack_coverage(tables: list[DirectionTable]) -> float:
    """coverage_4d of the union of the views' lit onion bins."""
    bins = [t.image.onion_bin[t.image.mask == 1] for t in tables]
    return union_count(bins) / N_BINS


def write_stack(path: str | os.PathLike, tables: list[DirectionTable],
                extra_attrs: dict | None = None) -> Path:
    """Write ``tables`` as one stacked table file (atomically; temp file + rename).

    Each view is first written with :func:`brdfdiff.tables.schema.write_table` to a
    temporary file and copied into group ``view{k}`` (datasets and attributes unchanged).
    """
    final = Path(path)
    if not tables:
        raise InvalidInput("a stack needs at least one view")
    if not final.parent.is_dir():
        raise TableError(f"{final}: output directory {final.parent} does not exist")
    tmp = _temp_path(final)
    parts = []
    try:
        union = np.zeros(N_BINS, dtype=np.uint32)
        with h5py.File(tmp, "w") as out:
            for k, t in enumerate(tables):
                part = _temp_path(final)
                parts.append(part)
                write_table(part, t)
                with h5py.File(part, "r") as src:
                    g = out.create_group(f"view{k}")
                    for name in src:
                        src.copy(src[name], g, name=name)
                    for a, v in src.attrs.items():
                        g.attrs[a] = v
                    g.attrs["stack_view"] = k
                part.unlink()
                union += t.onion_histogram.astype(np.uint32).ravel()
            out.create_dataset("onion_histogram_union",
                               data=union.reshape(tables[0].onion_histogram.shape))
            isos = [_iso_of(t) for t in tables]
            out.create_dataset("iso_histogram_union",
                               data=np.sum([h.astype(np.uint32) for h in isos], axis=0,
                                           dtype=np.uint32))
            a = out.attrs
            a["stack_schema_version"] = STACK_SCHEMA_VERSION
            a["schema_version"] = SCHEMA_VERSION
            a["generator"] = GENERATOR
            a["renderer_version"] = RENDERER_VERSION
            a["stack_size"] = len(tables)
            a["coverage_4d_union"] = stack_coverage(tables)
            a["coverage_iso_union"] = iso_union_coverage(isos)
            a["coverage_iso_views"] = json.dumps(
                [float(np.count_nonzero(h)) / N_ISO_CELLS for h in isos])
            a["coverage_4d_views"] = json.dumps([float(t.coverage_4d) for t in tables])
            a["dark_fraction_views"] = json.dumps([float(t.dark_fraction) for t in tables])
            a["surface"] = tables[0].recipe.surface
            a["surface_params"] = json.dumps(tables[0].surface_params, sort_keys=True)
            a["surface_params_views"] = json.dumps([t.surface_params for t in tables],
                                                   sort_keys=True)
            a["width"] = tables[0].width
            a["height"] = tables[0].height
            a["recipe_digest"] = recipe_digest([t.recipe.to_json() for t in tables])
            for key, v in (extra_attrs or {}).items():
                a[key] = v if isinstance(v, str | int | float) else json.dumps(v, sort_keys=True)
        commit(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        for p in parts:
            p.unlink(missing_ok=True)
        raise
    return final


def read_stack(path: str | os.PathLike, load_geometry: bool = True) -> list[LoadedTable]:
    """Per-view :class:`brdfdiff.tables.schema.LoadedTable` objects of a stacked table file.

    Each view's ``path`` is the stack file; its ``attrs`` are the view group's attributes
    (decoded as :func:`brdfdiff.tables.schema.read_table` does) plus ``stack_view`` and
    ``stack_size``.

    Raises
    ------
    TableError
        Missing file, not HDF5, not a stack, or a view missing datasets / with bad shapes.
    """
    return _read_stack(path, load_geometry)[0]


def _read_stack(path, load_geometry: bool):
    # (views, decoded root attributes), in one opening of the file
    p = Path(path)
    views = []
    with open_h5(p, "stack") as f:
        if "stack_size" not in f.attrs:
            raise TableError(f"{p}: not a stacked table (no stack_size attribute)")
        n = int(f.attrs["stack_size"])
        for k in range(n):
            name = f"view{k}"
            if name not in f:
                raise TableError(f"{p}: missing group {name}")
            g = f[name]
            missing = [d for d in _REQUIRED_2D + _REQUIRED_3D if d not in g]
            if missing:
                raise TableError(f"{p}: {name} missing dataset(s) {', '.join(missing)}")
            attrs = decode_attrs(g.attrs, f"{p}: {name}")
            attrs["stack_view"] = k
            attrs["stack_size"] = n
            shape = (int(attrs["height"]), int(attrs["width"]))
            keys = list(_REQUIRED_2D) + (list(_REQUIRED_3D) if load_geometry else [])
            keys += [e for e in ("onion_histogram", "half_diff_histogram", "iso_histogram")
                     if e in g]
            data = {d: g[d][()] for d in keys}
            if "iso_histogram" not in data:  # written before the isotropic domain was kept
                data["iso_histogram"] = _lit_iso_histogram(data).astype(np.uint32)
            if "coverage_iso" not in attrs:
                attrs["coverage_iso"] = float(np.count_nonzero(data["iso_histogram"])) / \
                    N_ISO_CELLS
            for d in _REQUIRED_2D:
                if data[d].shape != shape:
                    raise TableError(f"{p}: {name}/{d} has shape {data[d].shape}, "
                                     f"expected {shape}")
            views.append(LoadedTable(path=p, data=data, attrs=attrs,
                                     digest=content_digest(data)))
        root = {a: _decode(v) for a, v in f.attrs.items()}
    return views, root


_TILED_KEYS = ("theta_i", "phi_i", "theta_v", "phi_v", "mask", "light_distance")


class StackTable(ShortRepr):
    """A view stack read from disk (``tables/FORMAT.md``, "Stacked tables").

    Offers what a :class:`~brdfdiff.tables.schema.LoadedTable` offers (``name``, ``width``,
    ``height`` of one view, ``attrs``, ``digest``, ``path``, ``data``) so that listings and
    downloads treat stacks like tables.  ``data`` holds the views stacked vertically (view k
    occupies rows ``k H .. (k + 1) H - 1``); ``attrs["coverage_4d"]`` is the union coverage and
    ``attrs["dark_fraction"]`` the mean over the views; ``attrs["scene"]`` is the first view's
    scene and ``attrs["scenes"]`` lists all of them.
    """

    def __init__(self, path: Path, name: str, views: list[LoadedTable], union: float):
        self.path = Path(path)
        self.views = views
        self._name = name
        first = views[0].attrs
        self.attrs = {
            "name": name,
            "surface": first["surface"],
            "surface_params": first["surface_params"],
            "width": views[0].width,
            "height": views[0].height,
            "stack_size": len(views),
            "coverage_4d": float(union),
            "coverage_4d_views": [float(v.attrs["coverage_4d"]) for v in views],
            "coverage_iso": iso_union_coverage([v.data["iso_histogram"] for v in views]),
            "coverage_iso_views": [float(v.attrs["coverage_iso"]) for v in views],
            "dark_fraction": float(np.mean([float(v.attrs["dark_fraction"]) for v in views])),
            "dark_fraction_views": [float(v.attrs["dark_fraction"]) for v in views],
            "scene": views[0].attrs.get("scene"),
            "scenes": [v.attrs.get("scene") for v in views],
        }
        self.digest = hashlib.sha256("".join(v.digest for v in views).encode()).hexdigest()
        self._data = None

    @property
    def name(self) -> str:
        return self._name

    @property
    def width(self) -> int:
        return self.views[0].width

    @property
    def height(self) -> int:
        return self.views[0].height

    @property
    def data(self) -> dict:
        """The views' per-pixel datasets stacked vertically, plus ``onion_histogram`` and
        ``half_diff_histogram`` summed over the views (when every view has them)."""
        if self._data is None:
            data = {k: np.concatenate([v.data[k] for v in self.views], axis=0)
                    for k in _TILED_KEYS}
            for k in ("onion_histogram", "half_diff_histogram", "iso_histogram"):
                if all(k in v.data for v in self.views):
                    data[k] = np.sum([v.data[k].astype(np.uint64) for v in self.views], axis=0)
            self._data = data
        return self._data

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]

    def __repr__(self) -> str:
        """Name, views and size, surface, union coverage, lit pixels, each view's coverage
        (at most 10 lines; the full attributes are :attr:`attrs` and the HTML display)."""
        counts = [lit_pixel_count(v.data) for v in self.views]
        lit = None if any(c is None for c in counts) else sum(counts)
        rows = [f"view {k}: coverage_4d {percent(v.attrs.get('coverage_4d'))}  coverage_iso "
                f"{percent(v.attrs.get('coverage_iso'))}" + ("" if c is None else
                                                              f"  {c:,} lit pixels")
                for k, (v, c) in enumerate(zip(self.views, counts, strict=True))]
        if len(rows) > 5:
            rows = rows[:4] + [f"… {len(rows) - 4} more views"]
        size = f"{len(self.views)} views of {self.width}x{self.height}"
        return short_table_repr("StackTable", self, lit, size, rows)

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.notebook.tables.table_html`)."""
        return table_html(self)


def read_stack_table(path: str | os.PathLike, name: str | None = None,
                     load_geometry: bool = True) -> StackTable:
    """A stack file as one :class:`StackTable` (its views, union coverage and attributes).

    Raises
    ------
    TableError
        As :func:`read_stack`, or when the union coverage attribute is missing.
    """
    views, root = _read_stack(path, load_geometry)
    if "coverage_4d_union" not in root:
        raise TableError(f"{path}: missing attribute coverage_4d_union")
    if name is None:
        name = root.get("stack_name", Path(path).stem)
    return StackTable(Path(path), str(name), views, float(root["coverage_4d_union"]))


def is_stack_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` is an HDF5 file with the stack layout (a ``stack_size`` attribute)."""
    try:
        with h5py.File(path, "r") as f:
            return "stack_size" in f.attrs
    except OSError:
        return False


def read_any_table(path: str | os.PathLike, load_geometry: bool = True):
    """A single table (:class:`~brdfdiff.tables.schema.LoadedTable`) or a stack
    (:class:`StackTable`), whichever the file holds.

    Raises
    ------
    TableError
        Missing file, not HDF5, or neither layout.
    """
    p = Path(path)
    if not p.is_file():
        raise TableError(f"{p}: no such table file")
    if is_stack_file(p):
        return read_stack_table(p, load_geometry=load_geometry)
    return read_table(p, load_geometry=load_geometry)


def stack_info(path: str | os.PathLike) -> dict:
    """JSON-able summary of a stack file: union coverage and each view's
    :func:`~brdfdiff.tables.schema.table_info`-style record."""
    stack = read_stack_table(path, load_geometry=False)
    views = []
    for k, v in enumerate(stack.views):
        mask = v.data["mask"]
        views.append({
            "view": k, "coverage_4d": float(v.attrs["coverage_4d"]),
            "coverage_iso": float(v.attrs["coverage_iso"]),
            "dark_fraction": float(v.attrs["dark_fraction"]),
            "pixels": {"background": int(np.count_nonzero(mask == 0)),
                       "lit": int(np.count_nonzero(mask == 1)),
                       "shadowed": int(np.count_nonzero(mask == 2)),
                       "facing_away": int(np.count_nonzero(mask == 3))},
            "camera": v.attrs.get("camera"), "light": v.attrs.get("light"),
            "scene": v.attrs.get("scene"), "content_digest": v.digest,
        })
    a = stack.attrs
    return {"file": str(stack.path), "name": stack.name, "kind": "stack",
            "stack_size": len(stack.views), "surface": a["surface"],
            "surface_params": a["surface_params"], "width": stack.width,
            "height": stack.height, "coverage_4d": a["coverage_4d"],
            "coverage_4d_views": a["coverage_4d_views"], "coverage_iso": a["coverage_iso"],
            "coverage_iso_views": a["coverage_iso_views"], "dark_fraction": a["dark_fraction"],
            "views": views, "content_digest": stack.digest,
            "recipe_digest": recipe_digest([v.attrs["recipe"] for v in stack.views])}


def iso_union_coverage(histograms) -> float:
    """coverage_iso of the union of views: occupied share of the 1,183 isotropic cells over
    the sum of the views' ``iso_histogram`` arrays."""
    total = np.sum([np.asarray(h, np.uint64) for h in histograms], axis=0)
    return float(np.count_nonzero(total)) / N_ISO_CELLS


def write_direction_csv(table, path: str | os.PathLike) -> int:
    """Write the per-pixel direction list of a table or stack as CSV (atomically).

    Columns ``x, y, mask, theta_i, phi_i, theta_v, phi_v`` (angles in degrees, local frame), one
    row per surface pixel (mask != 0); a stack gets a leading ``view`` column and ``y`` counts
    rows within its view.

    Parameters
    ----------
    table : LoadedTable or StackTable
    path : path-like

    Returns
    -------
    int
        Rows written.
    """
    views = len(getattr(table, "views", [])) or 1
    mask = table["mask"]
    rows, cols = np.nonzero(mask)
    deg = {k: np.degrees(table[k][rows, cols].astype(np.float64)) for k in
           ("theta_i", "phi_i", "theta_v", "phi_v")}
    view_of = rows // table.height
    body = np.column_stack([cols, rows - view_of * table.height, mask[rows, cols],
                            deg["theta_i"], deg["phi_i"], deg["theta_v"], deg["phi_v"]])
    fmt = ["%d", "%d", "%d"] + ["%.6f"] * 4
    header = "x,y,mask,theta_i,phi_i,theta_v,phi_v"
    if views > 1:
        body = np.column_stack([view_of, body])
        fmt = ["%d"] + fmt
        header = "view," + header
    final = Path(path)
    if not (final.parent if str(final.parent) else Path(".")).is_dir():
        raise InvalidInput(f"{final}: directory {final.parent} does not exist")
    stack = f" ({views} views)" if views > 1 else ""
    with atomic_path(final) as tmp, open(tmp, "w") as fh:
        fh.write(f"# brdfdiff direction list: {table.name} {table.width}x{table.height}{stack}; "
                 "x = column, y = row (0 = top); mask 1 lit, 2 shadowed, 3 facing away; angles "
                 "in degrees in the local frame (z = normal, x = tangent)\n")
        fh.write(header + "\n")
        np.savetxt(fh, body, delimiter=",", fmt=fmt)
    return len(rows)
