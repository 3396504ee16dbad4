"""Pictures of a blind-spot report: an RGB image of its cells, and a PNG figure (matplotlib).

:func:`blindspot_image` colours the seen and unseen difference on the unfolded cell layout
(numpy only).  :func:`blindspot_figure_png` draws two panels, the difference ``D_c`` in the
cells the table sees and in the cells it does not, on one shared log colour scale (matplotlib,
loaded only when a figure is drawn).  A 4D report is drawn on the unfolded onion-slice layout
of :func:`brdfdiff.precompute.coverage.unfold_onion` (HFM16 Fig. 10), an isotropic one on
that of :func:`brdfdiff.precompute.coverage.unfold_iso`: one block of theta_lo (rows) by
theta_hi (columns) per |phi_i - phi_o| bin.  :func:`write_blindspot_figure` writes the PNG
atomically (:func:`brdfdiff.infra.atomic.atomic_path`: a temporary name, then a rename).
"""

from __future__ import annotations

import io
import os
import textwrap
from pathlib import Path

import numpy as np

from brdfdiff.display import quantize_uint8
from brdfdiff.errors import InvalidInput
from brdfdiff.infra.atomic import atomic_path
from brdfdiff.precompute.coverage import N_ISO_BINS, N_NODES, unfold_iso, unfold_onion

from .report import BlindSpotReport, format_percent

__all__ = ["blindspot_image", "blindspot_figure_png", "write_blindspot_figure"]


def blindspot_image(report: BlindSpotReport, decades: float = 4.0) -> np.ndarray:
    """The seen and unseen difference on the unfolded cell layout, as an RGB image.

    4D: the layout of :func:`brdfdiff.precompute.coverage.unfold_onion` (HFM16 Fig. 10):
    13 x 13 blocks (alpha_i rows, beta_i columns), each 13 x 13 (alpha_o rows, beta_o
    columns); row 0 is alpha = -90 degrees (draw with ``origin="lower"`` to match
    ``plot_table``).  Isotropic: :func:`brdfdiff.precompute.coverage.unfold_iso`, 13 rows
    (theta_lo) by 13 blocks of |delta phi| of 13 columns (theta_hi).  Brightness is
    ``log10 D_c`` over ``decades`` decades below the largest D_c; seen cells are blue, unseen
    cells orange, cells without difference black.

    Parameters
    ----------
    report : BlindSpotReport
    decades : float
        Dynamic range of the log scale (> 0).

    Returns
    -------
    ndarray of shape (169, 169, 3) (4D) or (13, 169, 3) (isotropic), uint8
    """
    if not decades > 0:
        raise InvalidInput(f"decades: expected > 0, got {decades!r}")
    unfold = unfold_onion if report.domain == "4d" else unfold_iso
    d = unfold(np.asarray(report.cell_difference, float))
    seen = unfold(np.asarray(report.seen, bool))
    v = np.zeros_like(d)
    top = d.max() if d.size else 0.0
    if top > 0:
        pos = d > 0
        v[pos] = np.clip(1.0 + np.log10(d[pos] / top) / decades, 0.0, 1.0)
        v[pos] = np.maximum(v[pos], 0.08)  # any difference stays visible
    seen_rgb = np.array([0.25, 0.6, 1.0])
    unseen_rgb = np.array([1.0, 0.55, 0.1])
    rgb = np.where(seen[..., None], seen_rgb, unseen_rgb) * v[..., None]
    return quantize_uint8(rgb)


def blindspot_figure_png(report: BlindSpotReport, title: str = "", decades: float = 6.0,
                         dpi: int = 110) -> bytes:
    """The seen / unseen difference panels of ``report`` as PNG bytes.

    Parameters
    ----------
    report : BlindSpotReport
    title : str
        Figure title (e.g. the BRDF pair and the surface).
    decades : float
        Decades of ``D_c`` below the largest shown by the colour scale.
    dpi : int

    Returns
    -------
    bytes
        A PNG (about 1375 x 700 pixels at the default dpi; 1375 x 600 for an isotropic
        report).

    Notes
    -----
    Uses matplotlib's object API (no pyplot state), so the service's worker threads may call
    it concurrently.
    """
    import matplotlib
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    d = np.asarray(report.cell_difference, float)
    seen = np.asarray(report.seen, bool)
    top = float(d.max())
    vmax = top if top > 0 else 1.0
    norm = LogNorm(vmin=vmax * 10.0 ** (-decades), vmax=vmax)
    seen_total = float(d[seen].sum())
    total = float(d.sum())
    unseen_share = None if total <= 0 else 1.0 - seen_total / total
    panels = [
        (np.where(seen, d, 0.0), f"seen difference: visible_fraction "
                                 f"{format_percent(report.visible_fraction)}"),
        (np.where(seen, 0.0, d), f"unseen difference: {format_percent(unseen_share)} of the total"),
    ]
    iso = report.domain == "isotropic"
    fig = Figure(figsize=(12.5, 5.5 if iso else 6.4), layout="constrained")
    axes = fig.subplots(2, 1) if iso else fig.subplots(1, 2)
    # an isotropic report draws its own background (the cells with theta_lo > theta_hi do not
    # exist), so its masked cells are transparent
    cmap = matplotlib.colormaps["magma"].with_extremes(bad="none" if iso else "#202020")
    im = None
    for ax, (cells, label) in zip(axes, panels, strict=True):
        if iso:
            img = unfold_iso(cells)
            # cells with theta_lo > theta_hi do not exist: light grey, not "no difference"
            lo = np.arange(N_ISO_BINS)[:, None]
            hi = np.tile(np.arange(N_ISO_BINS), N_ISO_BINS)[None, :]
            ax.imshow(np.where(lo > hi, 0.82, 0.125), cmap="gray", vmin=0, vmax=1,
                      interpolation="nearest", origin="lower", aspect="auto")
        else:
            img = unfold_onion(cells)
        im = ax.imshow(np.ma.masked_less_equal(img, 0.0), cmap=cmap, norm=norm,
                       interpolation="nearest", origin="lower", aspect="auto" if iso else None)
        if iso:
            _iso_axes(ax)
        else:
            for k in range(1, N_NODES):
                ax.axhline(k * N_NODES - 0.5, color="w", lw=0.25, alpha=0.5)
                ax.axvline(k * N_NODES - 0.5, color="w", lw=0.25, alpha=0.5)
            ax.set_xlabel("blocks: beta_i (-90..90); inside: beta_o")
            ax.set_ylabel("blocks: alpha_i (-90..90); inside: alpha_o")
            ax.set_xticks([])
            ax.set_yticks([])
        ax.set_title(label, fontsize=11)
    cb = fig.colorbar(im, ax=list(axes), shrink=0.8, pad=0.01)
    cb.set_label(f"D_c per {'isotropic' if iso else 'onion'} cell ({report.measure})")
    lines = [title] if title else []
    lines.append(f"domain_error {report.domain_error:.4g}, seen_error "
                 + ("n/a" if report.seen_error is None else f"{report.seen_error:.4g}")
                 + f", {report.samples_per_cell} "
                 + ("sample" if report.samples_per_cell == 1 else "samples")
                 + " per cell; dark grey: no difference"
                 + ("; light grey: no such cell (θ_lo > θ_hi)" if iso else ""))
    if report.unseen_regions:
        lines.append(textwrap.fill("largest unseen: " + "; ".join(
            r["description"] for r in report.unseen_regions), width=150))
    fig.suptitle("\n".join(lines), fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def _iso_axes(ax) -> None:
    """Block lines and labels of the :func:`unfold_iso` layout."""
    n = N_ISO_BINS
    width = 180.0 / n
    for k in range(1, n):
        ax.axvline(k * n - 0.5, color="w", lw=0.6, alpha=0.7)
    ax.set_xticks([k * n + (n - 1) / 2 for k in range(n)],
                  [f"{k * width:.0f}–{(k + 1) * width:.0f}°" for k in range(n)], fontsize=7)
    ax.set_yticks([-0.5, (n - 1) / 2, n - 0.5], ["0°", "45°", "90°"], fontsize=7)
    ax.set_xlabel("blocks: |φi − φo|; inside each block: θ_hi 0–90° (the larger of θi, θo)")
    ax.set_ylabel("θ_lo")


def write_blindspot_figure(report: BlindSpotReport, out: str | os.PathLike, title: str = "",
                           decades: float = 6.0, dpi: int = 110) -> Path:
    """Write :func:`blindspot_figure_png` to ``out`` (atomically; its directory must exist).

    Returns
    -------
    Path
        ``out``.
    """
    data = blindspot_figure_png(report, title, decades, dpi)
    out = Path(out)
    with atomic_path(out) as tmp:
        tmp.write_bytes(data)
    return out
