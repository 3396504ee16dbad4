"""Coverage of shipped recipes and view stacks at several image sizes (the README's table).

    python bench/coverage_report.py                          # surface2, surface2-opt, waves,
                                                             # waves-stack4, waves-stack8,
                                                             # waves-iso, waves-iso-stack2
    python bench/coverage_report.py waves --sizes 1280x960   # one name, one size
    python bench/coverage_report.py --figure docs/thetahd.png surface2-opt waves

For every name (a recipe of ``tables/recipes`` or a stack of ``tables/recipes/stacks``) and
size it builds the table(s) in memory and prints:

* ``coverage_4d`` (HFM16 Section 4; for a stack the union of its views' lit onion bins);
* ``coverage_iso``: the share of the 1,183 cells of the isotropic domain (theta_i, theta_o,
  |delta phi|, folded by reciprocity; ``tables/FORMAT.md``) holding a lit pixel, for a stack
  over the union of its views, and the lowest of the views' own;
* the dark fraction (a stack: its largest over the views);
* the light-view separation band: the angle between the directions to the light and to the
  camera at the lit pixels, 1st to 99th percentile (a single point light and camera fix it up
  to the field of view and the light distance);
* the theta_d range over the lit pixels: lowest to highest 1-degree bin of ``hd_bin``
  (Rusinkiewicz 1998), the rule of ``tables optimize --theta-d-span``.

``--figure`` writes the theta_h / theta_d histograms (HFM16 Fig. 14) of the names side by side
at the first size.  Nothing is cached: every figure is recomputed from the recipes.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.coverage import N_NODES
from brdfdiff.precompute.recipes import shipped_recipes, shipped_stacks
from brdfdiff.tables.stackfile import iso_union_coverage

DEFAULT = ("surface2", "surface2-opt", "waves", "waves-stack4", "waves-stack8", "waves-iso",
           "waves-iso-stack2")
SIZES = ("320x240", "640x480", "1280x960", "1920x1440")


def _views(name: str, width: int, height: int) -> list:
    recipes, stacks = shipped_recipes(), shipped_stacks()
    if name in recipes:
        return [recipes[name].with_size(width, height)]
    if name in stacks:
        return list(stacks[name].with_size(width, height).views)
    raise SystemExit(f"unknown recipe or stack {name!r}; known: "
                     f"{', '.join(list(recipes) + list(stacks))}")


def _separation_deg(table) -> np.ndarray:
    """Angle (degrees) between the directions to the light and to the camera, lit pixels."""
    img = table.image
    lit = img.mask == 1
    pos = img.position[lit].astype(np.float64)
    scene = table.recipe.scene
    to_light = np.asarray(scene.light().position) - pos
    to_cam = np.asarray(scene.camera(table.recipe.fov_deg).position) - pos
    to_light /= np.linalg.norm(to_light, axis=1, keepdims=True)
    to_cam /= np.linalg.norm(to_cam, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(to_light * to_cam, axis=1), -1.0, 1.0)))


def _theta_d_bins(table) -> np.ndarray:
    """1-degree theta_d bins of the lit pixels (bin d holds theta_d in [d, d + 1) degrees)."""
    hd = table.image.hd_bin
    return (hd[hd >= 0] % 90).astype(np.int64)


def measure(name: str, width: int, height: int) -> dict:
    """Coverage, dark fraction, separation band and theta_d range of one name at one size."""
    t0 = time.perf_counter()
    tables = [build_table(r) for r in _views(name, width, height)]
    bins = np.unique(np.concatenate([t.image.onion_bin[t.image.mask == 1] for t in tables]))
    sep = np.concatenate([_separation_deg(t) for t in tables])
    td = np.concatenate([_theta_d_bins(t) for t in tables])
    return {
        "name": name, "views": len(tables), "width": width, "height": height,
        "coverage_4d": bins.size / N_NODES**4,
        "coverage_iso": iso_union_coverage([t.iso_histogram for t in tables]),
        "coverage_iso_view_min": min(t.coverage_iso for t in tables),
        "dark": max(t.dark_fraction for t in tables),
        "separation": np.percentile(sep, [1, 99]),
        "theta_d": (int(td.min()), int(td.max()) + 1),
        "seconds": time.perf_counter() - t0,
        "tables": tables,
    }


def figure(rows: list[dict], out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(rows), figsize=(4.6 * len(rows), 4.4),
                             constrained_layout=True, squeeze=False)
    for ax, row in zip(axes[0], rows, strict=True):
        hist = sum(t.half_diff_histogram.astype(np.float64) for t in row["tables"])
        ax.imshow(np.log1p(hist.T), origin="lower", extent=[0, 90, 0, 90], cmap="magma",
                  aspect="equal")
        lo, hi = row["theta_d"]
        ax.set_title(f"{row['name']} ({row['width']}x{row['height']})\n"
                     f"coverage {100 * row['coverage_4d']:.1f} %, "
                     f"theta_d {lo:.0f}-{hi:.0f} deg", fontsize=10)
        ax.set_xlabel("theta_h [deg]")
        ax.set_ylabel("theta_d [deg]")
    fig.savefig(out, dpi=100)
    plt.close(fig)
    print(f"-> {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", default=list(DEFAULT))
    ap.add_argument("--sizes", nargs="+", default=list(SIZES), metavar="WxH")
    ap.add_argument("--figure", metavar="PNG", help="theta_h/theta_d panels at the first size")
    args = ap.parse_args()
    sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes]
    print("| name | views | size | coverage_4d | coverage_iso (lowest view) | dark (max) | "
          "separation 1-99 % [deg] | theta_d min-max [deg] | build s |")
    print("|---|---|---|---|---|---|---|---|---|")
    first = []
    for name in args.names:
        for k, (w, h) in enumerate(sizes):
            row = measure(name, w, h)
            sep, td = row["separation"], row["theta_d"]
            print(f"| {name} | {row['views']} | {w}x{h} | {100 * row['coverage_4d']:.2f} % | "
                  f"{100 * row['coverage_iso']:.2f} % ({100 * row['coverage_iso_view_min']:.1f}"
                  f" %) | {row['dark']:.3f} | {sep[0]:.0f}-{sep[1]:.0f} | "
                  f"{td[0]:.0f}-{td[1]:.0f} | {row['seconds']:.1f} |", flush=True)
            if k == 0 and args.figure:
                first.append(row)
            else:
                row.pop("tables")
    if args.figure:
        figure(first, args.figure)


if __name__ == "__main__":
    main()
