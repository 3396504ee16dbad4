"""Loading BRDFs from files, uploads and specs; format detection."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from brdfdiff.brdf.measured.grid import parse_grid_bytes
from brdfdiff.brdf.measured.merl import parse_merl_bytes
from brdfdiff.brdf.measured.rgl import parse_rgl_bytes
from brdfdiff.brdf.measured.utia import UTIA_NBYTES, parse_utia_bytes
from brdfdiff.errors import InvalidInput
from brdfdiff.infra.files import read_text

from .base import BRDF, BRDFError
from .spec import parse_material

__all__ = ["detect_format", "load_brdf", "load_brdf_bytes"]

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
TENSOR_MAGIC = b"tensor_file\x00"
UNRECOGNISED = ("unrecognised BRDF format (expected MERL .binary, UTIA .bin, RGL .bsdf, "
                "brdfdiff .h5)")


def _merl_header_ok(data: bytes) -> bool:
    if len(data) < 12:
        return False
    dims = tuple(int(v) for v in np.frombuffer(data[:12], dtype="<i4"))
    return dims in ((90, 90, 180), (90, 90, 360))


def detect_format(data: bytes, filename: str) -> str:
    """Return ``"merl"``, ``"utia"``, ``"rgl"`` or ``"brdfdiff-grid"`` for file bytes.

    Content first: the HDF5 signature (at offset 0, 512, 1024 or 2048) and the RGL
    ``tensor_file`` magic; then the name (``.binary`` MERL, ``.bin`` UTIA, ``.bsdf`` RGL,
    ``.h5``/``.hdf5`` grid) so that a damaged file gets that format's specific error; then the
    size (exact UTIA size) or a MERL header.

    Raises
    ------
    BRDFError
        ``"<name>: unrecognised BRDF format (expected ...)"``.
    """
    name = os.path.basename(str(filename))
    ext = Path(name).suffix.lower()
    for offset in (0, 512, 1024, 2048):
        if data[offset:offset + 8] == HDF5_SIGNATURE:
            return "brdfdiff-grid"
    if data[:12] == TENSOR_MAGIC:
        return "rgl"

    if ext == ".binary":
        return "merl"
    if ext == ".bin":
        if len(data) != UTIA_NBYTES and _merl_header_ok(data):
            return "merl"
        return "utia"
    if ext == ".bsdf":
        return "rgl"
    if ext in (".h5", ".hdf5"):
        return "brdfdiff-grid"
    if len(data) == UTIA_NBYTES:
        return "utia"
    if _merl_header_ok(data):
        return "merl"
    raise BRDFError(f"{name}: {UNRECOGNISED}")


def load_brdf_bytes(data: bytes, filename: str) -> BRDF:
    """Build a measured BRDF from file bytes (e.g. an HTTP upload).

    Parameters
    ----------
    data : bytes
        File content.
    filename : str
        Original file name (its extension helps detection; it is used in messages).

    Raises
    ------
    BRDFError
        Unrecognised format or invalid file (the message names the file).
    """
    name = os.path.basename(str(filename))
    fmt = detect_format(data, name)
    if fmt == "merl":
        return parse_merl_bytes(data, name)
    if fmt == "utia":
        return parse_utia_bytes(data, name)
    if fmt == "rgl":
        return parse_rgl_bytes(data, name)
    return parse_grid_bytes(data, name)


def _load_spec_file(path: Path) -> BRDF:
    try:
        text = read_text(path, "material spec")
    except InvalidInput as exc:  # the BRDF readers' error type
        raise BRDFError(str(exc)) from None
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as exc:
        raise BRDFError(f"{path.name}: invalid JSON at line {exc.lineno} column {exc.colno}: "
                        f"{exc.msg}") from None
    try:
        return parse_material(spec)
    except BRDFError as exc:
        raise BRDFError(f"{path.name}: {exc}") from None


def load_brdf(source, label: str | None = None) -> BRDF:
    """Load a BRDF from any supported source.

    Parameters
    ----------
    source : BRDF, dict, str or os.PathLike
        * a :class:`BRDF` (returned as is);
        * a dict material spec (see :func:`brdfdiff.brdf.spec.parse_material`);
        * a string starting with ``{``: an inline JSON spec;
        * ``"@file.json"`` (or a path ending in ``.json``): a JSON spec file;
        * any other str/path: a measured BRDF file (MERL, UTIA, RGL, brdfdiff grid).
    label : str, optional
        Where the source came from (``"REF"``, ``"reference"``, a pair name): error messages
        then start with ``"label: "``.

    Raises
    ------
    BRDFError
        Invalid spec/file, unreadable file, unrecognised format.
    """
    if label is None:
        return _load(source)
    try:
        return _load(source)
    except BRDFError as exc:
        raise BRDFError(f"{label}: {exc}") from None


def _load(source) -> BRDF:
    if isinstance(source, BRDF):
        return source
    if isinstance(source, dict):
        return parse_material(source)
    if isinstance(source, str) and source.lstrip().startswith("{"):
        try:
            spec = json.loads(source)
        except json.JSONDecodeError as exc:
            raise BRDFError(f"inline spec: invalid JSON at column {exc.colno}: {exc.msg}") from None
        return parse_material(spec)
    if isinstance(source, str) and source.startswith("@"):
        return _load_spec_file(Path(source[1:]))
    if not isinstance(source, (str, os.PathLike)):
        raise BRDFError(f"BRDF source: expected a path, spec dict or JSON string, got "
                        f"{type(source).__name__}")
    path = Path(source)
    if path.suffix.lower() == ".json":
        return _load_spec_file(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BRDFError(f"{path}: cannot read BRDF file ({exc.strerror})") from None
    return load_brdf_bytes(data, path.name)
