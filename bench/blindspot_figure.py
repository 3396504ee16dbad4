"""Regenerate docs/blindspot.png and the numbers of docs/blindspot.md.

A GGX reference (alpha 0.2 plus a Lambertian base) against a "fit" that is the reference times
0.5 wherever both theta_i and theta_o exceed 80 degrees (a fit wrong only at grazing angles;
``--either`` uses "theta_i or theta_o", which surface2 sees: half of its lit pixels have
max(theta_i, theta_o) > 70 degrees).
Prints the image metrics of ``brdfdiff.compare`` on surface2 and the blind-spot report
(both measures), and writes the figure.

Usage::

    /work/venv/bin/python bench/blindspot_figure.py [--out docs/blindspot.png] [--tables DIR]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import brdfdiff
from brdfdiff import blindspot as bs
from brdfdiff.blindspot import write_blindspot_figure
from brdfdiff.brdf import parse_material
from brdfdiff.table_store import TableStore

REFERENCE = {"lobes": [{"model": "lambert", "params": {"albedo": 0.25}},
                       {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}]}
GRAZING_DEG = 80.0
FACTOR = 0.5


class GrazingFit:
    """The reference times ``factor`` where both (or, ``either``, one of) theta_i and theta_o
    exceed ``degrees`` (a user BRDF)."""

    name = "grazing-fit"

    def __init__(self, reference, degrees=GRAZING_DEG, factor=FACTOR, either=False):
        self.reference = reference
        self.limit = np.radians(degrees)
        self.factor = np.float32(factor)
        self.combine = np.maximum if either else np.minimum

    def evaluate(self, theta_i, phi_i, theta_o, phi_o):
        f = np.asarray(self.reference.evaluate(theta_i, phi_i, theta_o, phi_o), np.float32)
        grazing = self.combine(np.asarray(theta_i), np.asarray(theta_o)) > self.limit
        return np.where(grazing[:, None], self.factor * f, f)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    root = Path(__file__).resolve().parents[1]
    ap.add_argument("--out", default=str(root / "docs" / "blindspot.png"))
    ap.add_argument("--tables", default=None, help="table directory (default: the user cache)")
    ap.add_argument("--degrees", type=float, default=GRAZING_DEG)
    ap.add_argument("--factor", type=float, default=FACTOR)
    ap.add_argument("--either", action="store_true", help="theta_i OR theta_o above --degrees")
    args = ap.parse_args()

    ref = parse_material(REFERENCE)
    fit = GrazingFit(ref, args.degrees, args.factor, args.either)
    combine = np.maximum if args.either else np.minimum
    store = TableStore(args.tables) if args.tables else None
    result = brdfdiff.compare(ref, fit, surfaces=["surface2"],
                              metrics=["rmse", "psnr", "delta_e2000", "ssim", "c_ssim"],
                              tables=store)
    metrics = result.surfaces["surface2"].metrics
    table = (store or TableStore()).get("surface2")
    hist = table.data["onion_histogram"]
    lit = table.data["mask"] == 1
    grazing_px = combine(table.data["theta_i"], table.data["theta_v"])[lit] > np.radians(
        args.degrees)
    diff = {m: bs.domain_difference(ref, fit, measure=m) for m in bs.MEASURES}
    reports = {m: d.report(hist).to_json() for m, d in diff.items()}
    print(json.dumps({"metrics_surface2": metrics,
                      "lit_pixels_where_the_fit_is_wrong": float(grazing_px.mean()),
                      "coverage_4d": float(np.count_nonzero(hist)) / hist.size,
                      "blind_spot": reports}, indent=2, ensure_ascii=False))
    rep = diff["luminance"].report(hist)
    which = "max" if args.either else "min"
    title = (f"GGX alpha 0.2 + Lambert 0.25 vs the same x{args.factor:g} where {which}(θi, θo) > "
             f"{args.degrees:g}°, on surface2 (ΔE2000 {metrics['delta_e2000']:.3f}, "
             f"PSNR {metrics['psnr']:.1f} dB)")
    print(write_blindspot_figure(rep, args.out, title=title))


if __name__ == "__main__":
    main()
