"""Image file I/O for brdfdiff: OpenEXR (linear float) and PNG (display, 8 bit).

All writers are atomic: the file is written to a temporary file in the
destination directory and then moved into place with :func:`os.replace`, so a
reader never observes a partially written image (POSIX rename semantics).

Conventions
-----------
* EXR images are float32, either ``(H, W, 3)`` RGB (channels ``R``, ``G``,
  ``B``) or ``(H, W)`` single channel (channel ``Y``).  Pixel values are stored
  as 32-bit floats (no half conversion), so a write/read round trip is exact.
* PNG images are 8-bit sRGB-encoded, ``(H, W, 3)`` RGB or ``(H, W)`` grey.
  Float input is interpreted as display values in [0, 1] and quantised with
  ``round(255 * clip(x, 0, 1))``.

The new ``OpenEXR.File`` API (OpenEXR >= 3.3 Python bindings) is used.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np

from brdfdiff.display import quantize_uint8
from brdfdiff.errors import InvalidInput
from brdfdiff.infra import atomic

__all__ = ["write_exr", "read_exr", "write_png", "read_png", "atomic_path"]


def atomic_path(path: str | os.PathLike, suffix: str = ""):
    """Return a context manager giving a temporary path that replaces ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        Final destination.
    suffix : str
        Suffix of the temporary file (some writers pick the format from it).

    Examples
    --------
    >>> with atomic_path("out.txt") as tmp:  # doctest: +SKIP
    ...     open(tmp, "w").write("hello")
    """
    return _atomic_str(path, suffix)


@contextlib.contextmanager
def _atomic_str(path, suffix: str):
    directory = Path(path).parent if str(Path(path).parent) else Path(".")
    directory.mkdir(parents=True, exist_ok=True)
    with atomic.atomic_path(path, ".tmp" + suffix) as tmp:
        yield str(tmp)


def _check_finite_shape(image: np.ndarray, what: str) -> np.ndarray:
    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[..., 0]
    if not (arr.ndim == 2 or (arr.ndim == 3 and arr.shape[2] == 3)):
        raise InvalidInput(f"{what}: expected an (H, W) or (H, W, 3) array, got shape {arr.shape}")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise InvalidInput(f"{what}: empty image of shape {arr.shape}")
    return arr


def write_exr(path: str | os.PathLike, image: np.ndarray) -> Path:
    """Write a float image to an OpenEXR file atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination ``.exr`` file; parent directories are created.
    image : ndarray, shape (H, W, 3) or (H, W)
        Linear pixel values (any real dtype, converted to float32).  RGB is
        stored as channels ``R``, ``G``, ``B``; a 2-D array as channel ``Y``.

    Returns
    -------
    pathlib.Path
        The written path.

    Raises
    ------
    ValueError
        If the shape is not (H, W) or (H, W, 3).
    """
    import OpenEXR

    arr = _check_finite_shape(image, "write_exr")
    if not np.issubdtype(arr.dtype, np.number):
        raise InvalidInput(f"write_exr: numeric array required, got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    if arr.ndim == 2:
        channels = {"Y": arr}
    else:
        channels = {
            "R": np.ascontiguousarray(arr[..., 0]),
            "G": np.ascontiguousarray(arr[..., 1]),
            "B": np.ascontiguousarray(arr[..., 2]),
        }
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_path(path, ".exr") as tmp:
        with OpenEXR.File(header, channels) as f:
            f.write(tmp)
    return Path(path)


def read_exr(path: str | os.PathLike) -> np.ndarray:
    """Read an OpenEXR file as float32.

    Parameters
    ----------
    path : str or os.PathLike
        Source ``.exr`` file.

    Returns
    -------
    ndarray, float32, shape (H, W, 3) or (H, W)
        RGB if the file has ``R``, ``G``, ``B`` channels, the single channel
        (``Y`` or the only channel present) otherwise.  Extra channels (alpha,
        AOVs) are ignored.

    Raises
    ------
    ValueError
        If the file has neither RGB nor exactly one channel.
    """
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as f:
        chans = {name: np.asarray(ch.pixels) for name, ch in f.channels().items()}
    if all(c in chans for c in "RGB"):
        return np.stack([chans[c] for c in "RGB"], axis=-1).astype(np.float32, copy=False)
    if "Y" in chans:
        return chans["Y"].astype(np.float32, copy=False)
    if len(chans) == 1:
        return next(iter(chans.values())).astype(np.float32, copy=False)
    raise InvalidInput(f"read_exr: {path} has channels {sorted(chans)}; expected R,G,B or Y")


def write_png(path: str | os.PathLike, image: np.ndarray) -> Path:
    """Write an 8-bit PNG atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination ``.png`` file; parent directories are created.
    image : ndarray, shape (H, W, 3) or (H, W)
        ``uint8`` values are written as is; float values are display values in
        [0, 1] (already sRGB-encoded), quantised as ``round(255 * clip(x, 0, 1))``.

    Returns
    -------
    pathlib.Path
        The written path.

    Raises
    ------
    ValueError
        On a bad shape, a non-finite float value or an unsupported dtype.
    """

    arr = _check_finite_shape(image, "write_png")
    if arr.dtype == np.uint8:
        u8 = arr
    elif np.issubdtype(arr.dtype, np.floating):
        if not np.all(np.isfinite(arr)):
            raise InvalidInput("write_png: image contains NaN or Inf")
        u8 = quantize_uint8(arr)
    else:
        raise InvalidInput(f"write_png: expected uint8 or float in [0,1], got dtype {arr.dtype}")
    data = encode_png(u8)
    with atomic_path(path, ".png") as tmp:
        Path(tmp).write_bytes(data)
    return Path(path)


def encode_png(image: np.ndarray) -> bytes:
    """The bytes of an 8-bit PNG of a uint8 image: the one encoder of every PNG brdfdiff writes
    (files, HTTP responses), so the same image gives the same bytes everywhere.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3) or (H, W), uint8

    Returns
    -------
    bytes
        PNG, zlib level 1 (fast; the images are heat maps and renders).
    """
    import io

    from PIL import Image

    arr = np.asarray(image)
    if arr.dtype != np.uint8 or arr.ndim not in (2, 3):
        raise InvalidInput(f"encode_png: expected a uint8 (H, W) or (H, W, 3) image, got "
                         f"{arr.dtype} {arr.shape}")
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(arr), mode="L" if arr.ndim == 2 else "RGB").save(
        buf, format="PNG", compress_level=1)
    return buf.getvalue()


def read_png(path: str | os.PathLike) -> np.ndarray:
    """Read a PNG (or any PIL-readable image) as uint8.

    Parameters
    ----------
    path : str or os.PathLike
        Source image file.

    Returns
    -------
    ndarray, uint8, shape (H, W, 3) or (H, W)
        RGB for colour images (alpha dropped), 2-D for greyscale ones.
    """
    from PIL import Image

    with Image.open(path) as img:
        if img.mode in ("L", "I;16", "I", "F"):
            return np.asarray(img.convert("L"))
        return np.asarray(img.convert("RGB"))
