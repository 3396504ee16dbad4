"""Writers of per-pixel difference maps (EXR float + PNG heat map).

The maps themselves come from the metrics (:data:`brdfdiff.metrics.MAPS`, computed by
:func:`brdfdiff.metrics.difference_maps`); this module only colours and writes them.
Published maps (float32, shape (H, W)):

* ``delta_e2000`` - CIEDE2000 of the display images (Sharma et al. 2005),
* ``ssim``        - SSIM map of display luma (Wang et al. 2004; 1 = equal),
* ``flip``        - LDR-FLIP map (Andersson et al. 2020; 0 = equal),
* ``abs_diff``    - mean over RGB of |ref - test| of the linear renders.

PNG heat maps use a 256-entry colormap LUT (matplotlib colormap sampled
once) applied with integer indexing, and a colour bar with the value range
drawn with PIL, so writing is fast (no matplotlib figure).  Each map's colour range and
colormap come from its :class:`brdfdiff.metrics.MapStyle`.

Pixels without a measurement (``SurfaceResult.missing_mask``: a missing bin of a measured
file, :data:`brdfdiff.engine.MISSING_DATA_RULE`) are marked in the files :func:`write_maps`
writes when given ``no_data``: NaN in the map's EXR (transparent or "no value" in EXR
viewers), :data:`NO_DATA_RGB` (mid grey, in none of the colormaps) in its PNG heat map, whose
colour range then comes from the other pixels.  The renders' files keep their 0 there.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from brdfdiff import imageio
from brdfdiff.errors import InvalidInput
from brdfdiff.metrics import MAPS

__all__ = ["heatmap_rgb", "map_heatmap", "write_maps", "MAP_NAMES",
           "MAP_RANGES", "NO_DATA_RGB"]

MAP_NAMES = tuple(MAPS)
#: Fixed display ranges of the heat maps (maps not listed: data min/max).
MAP_RANGES = {n: m.style.display_range for n, m in MAPS.items()
              if m.style.display_range is not None}
_LUTS: dict = {}
#: Colour of the pixels without a measurement in a PNG heat map (``no_data``).
NO_DATA_RGB = (128, 128, 128)


def _lut(name: str) -> np.ndarray:
    if name not in _LUTS:
        from matplotlib import colormaps  # the colormap registry needs no backend

        _LUTS[name] = (colormaps[name](np.linspace(0, 1, 256))[:, :3] * 255).round().astype(
            np.uint8
        )
    return _LUTS[name]


def heatmap_rgb(
    m: np.ndarray, vmin: float | None = None, vmax: float | None = None,
    cmap: str = "inferno", label: str = "", no_data: np.ndarray | None = None,
) -> np.ndarray:
    """Render a map as a uint8 RGB heat map with a colour bar and the value range.

    Parameters
    ----------
    m : ndarray, shape (H, W)
        Finite map values.
    vmin, vmax : float, optional
        Colour range; default the data min/max.
    cmap : str
        Matplotlib colormap name (sampled into a 256-entry LUT).
    label : str
        Text printed above the bar.
    no_data : ndarray of bool, shape (H, W), optional
        Pixels without a measurement: drawn in :data:`NO_DATA_RGB`, left out of the default
        colour range (their values are not read).

    Returns
    -------
    ndarray, uint8, shape (H, W + 70, 3) (at least 120 rows tall)
    """
    from PIL import Image, ImageDraw

    m = np.asarray(m, np.float32)
    if no_data is not None:
        no_data = np.asarray(no_data, bool)
        if no_data.shape != m.shape:
            raise InvalidInput(f"heatmap_rgb: no_data has shape {no_data.shape}, expected "
                               f"{m.shape}")
        if no_data.any():
            m = np.where(no_data, np.float32(0), m)
            valid = m[~no_data]
            vmin = (float(valid.min()) if valid.size else 0.0) if vmin is None else vmin
            vmax = (float(valid.max()) if valid.size else 1.0) if vmax is None else vmax
        else:
            no_data = None
    if m.ndim != 2 or not np.all(np.isfinite(m)):
        raise InvalidInput("heatmap_rgb needs a finite (H, W) map")
    lo = float(m.min()) if vmin is None else float(vmin)
    hi = float(m.max()) if vmax is None else float(vmax)
    span = hi - lo if hi > lo else 1.0
    lut = _lut(cmap)
    idx = np.clip((m - lo) * (255.0 / span), 0, 255).astype(np.uint8)
    h, w = m.shape
    H = max(h, 120)
    canvas = np.full((H, w + 70, 3), 255, np.uint8)
    canvas[:h, :w] = lut[idx]
    if no_data is not None:
        canvas[:h, :w][no_data] = NO_DATA_RGB
    top, bot = 16, H - 16
    ramp = np.linspace(255, 0, bot - top).astype(np.uint8)
    canvas[top:bot, w + 8 : w + 24] = lut[ramp][:, None, :]
    img = Image.fromarray(canvas)
    d = ImageDraw.Draw(img)
    d.text((w + 27, top - 4), f"{hi:.4g}", fill=(0, 0, 0))
    d.text((w + 27, bot - 10), f"{lo:.4g}", fill=(0, 0, 0))
    if label:
        d.text((w + 4, 2), label[:11], fill=(0, 0, 0))
    return np.asarray(img)


def map_heatmap(name: str, values: np.ndarray,
                data_range: tuple[float, float] | None = None,
                no_data: np.ndarray | None = None) -> np.ndarray:
    """The heat map of difference map ``name``, styled by its metric alone.

    The colour range and colormap are those of ``MAPS[name].style``
    (:class:`brdfdiff.metrics.MapStyle`); a map without a style's range gets the data range
    (``data_range``, when ``values`` is a reduced copy of the map whose range it is, else that
    of ``values``, less the ``no_data`` pixels) and its style's colormap, else inferno.
    ``brdfdiff compare --maps``, the HTTP map downloads and the notebook's thumbnails all draw
    through here; ``no_data`` (bool (H, W)) draws the pixels without a measurement in
    :data:`NO_DATA_RGB` (:func:`heatmap_rgb`).

    Returns
    -------
    ndarray of shape (H, W + bar, 3), uint8
        :func:`heatmap_rgb` of the map.
    """
    style = MAPS[name].style if name in MAPS else None
    vmin, vmax = style.display_range if style and style.display_range else (
        data_range if data_range is not None else (None, None))
    return heatmap_rgb(values, vmin, vmax, style.cmap if style else "inferno", name, no_data)


def write_maps(
    out_dir: str | os.PathLike,
    ref_linear: np.ndarray,
    test_linear: np.ndarray,
    ref_display: np.ndarray,
    test_display: np.ndarray,
    maps: dict[str, np.ndarray],
    prefix: str = "",
    no_data: np.ndarray | None = None,
) -> list[Path]:
    """Write maps (EXR + PNG heat map) and both renders (EXR + PNG), atomically.

    Parameters
    ----------
    out_dir : path
        Output directory (created).
    ref_linear, test_linear : ndarray, shape (H, W, 3)
        Linear renders -> ``{prefix}ref.exr``, ``{prefix}test.exr``.
    ref_display, test_display : ndarray, shape (H, W, 3)
        sRGB display images in [0, 1] -> ``{prefix}ref.png``, ``{prefix}test.png``.
    maps : dict of str -> ndarray (H, W)
        Each written as ``{prefix}{name}.exr`` (float) and ``{prefix}{name}.png``.
    prefix : str
        File-name prefix.
    no_data : ndarray of bool, shape (H, W), optional
        Pixels without a measurement (``SurfaceResult.missing_mask``): NaN in each map's EXR,
        :data:`NO_DATA_RGB` in its PNG (module docstring).  The renders are written as given.

    Returns
    -------
    list of pathlib.Path
        Written files.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [
        imageio.write_exr(out / f"{prefix}ref.exr", ref_linear),
        imageio.write_exr(out / f"{prefix}test.exr", test_linear),
        imageio.write_png(out / f"{prefix}ref.png", ref_display),
        imageio.write_png(out / f"{prefix}test.png", test_display),
    ]
    for name, m in maps.items():
        if np.asarray(m).shape != np.asarray(ref_linear).shape[:2]:
            raise InvalidInput(f"map {name!r} has shape {np.shape(m)}, expected image shape")
        exr = m
        if no_data is not None and np.any(no_data):
            exr = np.where(no_data, np.float32(np.nan), np.asarray(m, np.float32))
        written.append(imageio.write_exr(out / f"{prefix}{name}.exr", exr))
        written.append(imageio.write_png(out / f"{prefix}{name}.png",
                                         map_heatmap(name, m, no_data=no_data)))
    return written
