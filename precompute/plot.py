"""Figures of a direction table: onion-slice coverage (HFM16 Fig. 10), theta_h/theta_d
histogram (Fig. 14) and a mask preview.  I/O module (matplotlib, PNG)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from brdfdiff.infra.atomic import atomic_path

from .coverage import N_NODES, unfold_iso, unfold_onion

__all__ = ["plot_table"]


def plot_table(table, out: str | os.PathLike) -> Path:
    """Write a PNG with the three panels for a :class:`~brdfdiff.tables.schema.LoadedTable`."""
    # matplotlib's object API: no pyplot state, no backend switched in the caller's process
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    onion = table.data.get("onion_histogram")
    hd = table.data.get("half_diff_histogram")
    mask = table.data["mask"]
    a = table.attrs
    fig = Figure(figsize=(14, 11), layout="constrained")
    axes = fig.subplots(2, 2)
    axes = axes.ravel()
    ax = axes[0]
    img = unfold_onion(onion.astype(float))
    ax.imshow(np.log1p(img), cmap="viridis", interpolation="nearest", origin="lower")
    for k in range(1, N_NODES):
        ax.axhline(k * N_NODES - 0.5, color="w", lw=0.3)
        ax.axvline(k * N_NODES - 0.5, color="w", lw=0.3)
    ax.set_title(f"onion-slice coverage {100 * float(a['coverage_4d']):.1f} %\n"
                 "blocks: beta_i (x) / alpha_i (y); inside: beta_v / alpha_v")
    ax.set_xticks([])
    ax.set_yticks([])
    ax = axes[1]
    im = ax.imshow(np.log1p(hd.T.astype(float)), origin="lower", extent=[0, 90, 0, 90],
                   cmap="magma", aspect="equal")
    ax.set_xlabel("theta_h [deg]")
    ax.set_ylabel("theta_d [deg]")
    ax.set_title("theta_h / theta_d histogram (log(1 + count))")
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax = axes[2]
    cmap = ListedColormap(["black", "#f2d16b", "#3b5bdb", "#c92a2a"])
    ax.imshow(mask, cmap=cmap, vmin=0, vmax=3, interpolation="nearest")
    ax.set_title(f"{a.get('name', a['surface'])} {table.width}x{table.height}: "
                 f"lit / shadowed / facing away\ndark fraction {float(a['dark_fraction']):.3f}")
    ax.set_xticks([])
    ax.set_yticks([])
    ax = axes[3]
    iso = table.data.get("iso_histogram")
    n = iso.shape[0]
    unfolded = unfold_iso(iso.astype(float))
    ax.imshow(np.log1p(unfolded), cmap="viridis", interpolation="nearest", origin="lower",
              aspect="auto")
    for k in range(1, n):
        ax.axvline(k * n - 0.5, color="w", lw=0.3)
    ax.set_title(f"isotropic-domain coverage {100 * float(a['coverage_iso']):.1f} % of 1,183 "
                 "cells\nblocks: |phi_i - phi_o| 0-180 deg (x); inside: theta_hi (x), "
                 "theta_lo (y)")
    ax.set_xticks([])
    ax.set_yticks([])
    final = Path(out)
    with atomic_path(final) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    return final
