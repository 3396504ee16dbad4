"""PNG / EXR / CSV bytes for HTTP responses (in memory; the writers of :mod:`brdfdiff.imageio`)."""

from __future__ import annotations

import io
import tempfile
from pathlib import Path

import numpy as np

from brdfdiff import imageio
from brdfdiff import maps as maps_module
from brdfdiff.display import quantize_uint8

__all__ = ["to_uint8", "png_bytes", "exr_bytes", "heatmap_png", "directions_csv"]


def to_uint8(display: np.ndarray) -> np.ndarray:
    """Quantise a display image in [0, 1] as :func:`brdfdiff.imageio.write_png` does
    (``rint(clip(x, 0, 1) * 255)``, one fused pass)."""
    return quantize_uint8(display)


def png_bytes(image: np.ndarray) -> bytes:
    """8-bit PNG of a uint8 image, or of a float display image in [0, 1]: the bytes
    :func:`brdfdiff.imageio.write_png` writes for the same image.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3) or (H, W)
    """
    arr = np.asarray(image)
    if arr.dtype != np.uint8:
        arr = to_uint8(arr)
    return imageio.encode_png(arr)


def exr_bytes(image: np.ndarray) -> bytes:
    """Float32 OpenEXR file content (RGB, or channel ``Y`` for a 2-D map)."""
    with tempfile.TemporaryDirectory(prefix="brdfdiff-exr-") as tmp:
        path = Path(tmp) / "image.exr"
        imageio.write_exr(path, image)
        return path.read_bytes()


def heatmap_png(name: str, values: np.ndarray) -> bytes:
    """The heat-map PNG of difference map ``name``: the bytes ``brdfdiff compare --maps``
    writes (:func:`brdfdiff.maps.map_heatmap`, :func:`brdfdiff.imageio.encode_png`)."""
    return imageio.encode_png(maps_module.map_heatmap(name, values))


def directions_csv(table) -> bytes:
    """The per-pixel direction list of a table as CSV (as ``brdfdiff tables export``).

    Parameters
    ----------
    table : brdfdiff.tables.schema.LoadedTable

    Returns
    -------
    bytes
        A ``#`` comment line, the header ``x,y,mask,theta_i,phi_i,theta_v,phi_v`` and one row
        per surface pixel (angles in degrees).
    """
    mask = table["mask"]
    rows, cols = np.nonzero(mask)
    deg = [np.degrees(table[k][rows, cols].astype(np.float64))
           for k in ("theta_i", "phi_i", "theta_v", "phi_v")]
    body = np.column_stack([cols, rows, mask[rows, cols], *deg])
    buf = io.StringIO()
    buf.write(f"# brdfdiff direction list: {table.name} {table.width}x{table.height}; "
              "x = column, y = row (0 = top); mask 1 lit, 2 shadowed, 3 facing away; "
              "angles in degrees in the local frame (z = normal, x = tangent)\n")
    buf.write("x,y,mask,theta_i,phi_i,theta_v,phi_v\n")
    np.savetxt(buf, body, delimiter=",", fmt=["%d", "%d", "%d"] + ["%.6f"] * 4)
    return buf.getvalue().encode()
