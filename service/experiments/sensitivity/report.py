"""The experiment's outputs: CSV rows, the response plot and the summary (JSON and Markdown).
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from brdfdiff.engine import version
from brdfdiff.infra.atomic import atomic_path
from brdfdiff.json_safe import json_safe
from brdfdiff.metrics import METRICS

from .analysis import _main_rows, visible_fraction_medians
from .definitions import BASELINE_SURFACE, CSV_FIELDS, FILTER_LEVELS, MATERIALS


def write_csv(path, rows) -> Path:
    """Write the response rows (header :data:`CSV_FIELDS`); values with 17 significant digits."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_FIELDS)
        for m, k, f, level, s, metric, v in rows:
            w.writerow([m, k, f, f"{level:g}", s, metric, repr(float(v))])
    return path


def read_csv(path) -> list[tuple]:
    """Read rows written by :func:`write_csv` (level and value as floats)."""
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return [(r["material"], r["kind"], r["filter"], float(r["level"]), r["surface"],
                 r["metric"], float(r["value"])) for r in reader]


def _level_curves(rows, metric, filt, surfaces):
    """{surface: (levels, mean value over materials)} for one metric and filter."""
    vals = defaultdict(list)
    for _material, _, f, level, s, mm, v in rows:
        if mm == metric and f == filt:
            vals[(s, float(level))].append(v)
    curves = {}
    for s in surfaces:
        levels = sorted(lv for (ss, lv) in vals if ss == s)
        curves[s] = (np.array(levels), np.array([np.mean(vals[(s, lv)]) for lv in levels]))
    return curves


_UNITS = {"smoothing": "box width (azimuth samples)", "flattening": "blend weight",
          "resampling": "azimuth step (deg)"}


def write_plot(path, rows, metrics, filters, surfaces, title: str = "") -> Path:
    """Grid of metric value vs filter level: rows = metrics, columns = filters, lines =
    surfaces, each point the mean over the materials the filter was applied to.

    Non-finite points (PSNR of identical images) are left out.
    """
    # matplotlib's object API: no pyplot state, no backend switched in the caller's process
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    main = _main_rows(rows, metrics)
    fig = Figure(figsize=(3.6 * len(filters), 2.3 * len(metrics) + 0.6))
    axes = fig.subplots(len(metrics), len(filters), squeeze=False)
    colors = dict(zip(surfaces, colormaps["tab10"].colors, strict=False))
    for i, m in enumerate(metrics):
        for j, f in enumerate(filters):
            ax = axes[i][j]
            for s, (lv, mean) in _level_curves(main, m, f, surfaces).items():
                ok = np.isfinite(mean)
                ax.plot(lv[ok], mean[ok], marker="o", ms=3, lw=1.4 if s != "sphere" else 2.2,
                        ls="--" if s in ("sphere", "blob") else "-", color=colors[s], label=s)
            if i == 0:
                ax.set_title(f)
            if i == len(metrics) - 1:
                ax.set_xlabel(_UNITS.get(f, "level"))
            if j == 0:
                arrow = "lower" if METRICS[m].direction == "lower" else "higher"
                ax.set_ylabel(f"{m}\n({arrow} = similar)", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(surfaces), fontsize=9,
               bbox_to_anchor=(0.5, 1.0))
    if title:
        fig.suptitle(title, y=0.985 - 0.25 / fig.get_figheight(), fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.7 / fig.get_figheight()))
    path = Path(path)
    fig.savefig(path, dpi=90)
    return path


def _fmt(v: float) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.2f}"


def summary_markdown(summary: dict, surfaces, baseline: str = BASELINE_SURFACE) -> str:
    """Markdown table of the sensitivity ratios (rows = metrics, columns = surfaces)."""
    cols = [s for s in surfaces if s != baseline]
    lines = ["| metric | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for m, rec in summary.items():
        lines.append(f"| {m} | " + " | ".join(_fmt(rec["ratio"].get(s, float("nan")))
                                              for s in cols) + " |")
    return "\n".join(lines)


def write_summary(out_dir, result: dict, summary: dict, command: str = "") -> tuple[Path, Path]:
    """Write ``summary.json`` and ``summary.md`` into ``out_dir``."""
    out_dir = Path(out_dir)
    surfaces = result["surfaces"]
    doc = {
        "experiment": "sensitivity (HFM16 Sections 5.1, 5.2, 8; Fig. 15)",
        "brdfdiff": version(),
        "command": command,
        "resolution": result["resolution"],
        "region": result.get("region", "image"),
        "surfaces": surfaces,
        "materials": {m: {"kind": MATERIALS[m][0], "spec": MATERIALS[m][1]}
                      for m in result["materials"]},
        "filters": {f: list(FILTER_LEVELS[f]) for f in result["filters"]},
        "metrics": result["metrics"],
        "skipped_metrics": result["skipped"],
        "tasks": result["tasks"],
        "workers": result["workers"],
        "seconds": round(result["seconds"], 1),
        "definition": (
            "response = |value - identity| (identity: value for identical images; PSNR: display "
            "MSE 10^(-PSNR/10)); ratio(S, m) = mean response on S / mean response on "
            f"{BASELINE_SURFACE}, means over all (material, filter, level > 0)"),
        "sensitivity": summary,
        "visible_fraction": visible_fraction_medians(result["rows"], surfaces),
    }
    jpath = out_dir / "summary.json"
    jpath.write_text(json.dumps(json_safe(doc), indent=2, allow_nan=False) + "\n")
    md = [f"# Sensitivity ratios to the {BASELINE_SURFACE}", ""]
    if command:
        md += [f"Command: `{command}`", ""]
    md += [f"Resolution {result['resolution'][0]}x{result['resolution'][1]}, "
           f"{result['tasks']} (material, filter, level) tasks, {len(result['metrics'])} metrics, "
           f"{result['seconds']:.0f} s with {result['workers']} worker(s), metrics over "
           f"{'the lit pixels' if result.get('region') == 'lit' else 'the whole image'}.", "",
           doc["definition"] + ".", "", summary_markdown(summary, surfaces), "",
           "The median visible_fraction of the degraded pairs (the share of the BRDF "
           "difference in the cells the surface sees, on the pair's own domain: the isotropic "
           "domain when both BRDFs are isotropic, else the 4D onion cells; "
           "brdfdiff.blindspot):", "",
           "| surface | all pairs | pairs on the isotropic domain | pairs on the 4D domain "
           "| isotropic materials | anisotropic materials |", "|---|---|---|---|---|---|"]

    def cell(group):
        return f"{_fmt(group.get('median', float('nan')))} ({group.get('n', 0)})"

    md += [f"| {name} | {cell(v)} | {cell(v['by_domain']['isotropic'])} | "
           f"{cell(v['by_domain']['4d'])} | {cell(v['by_kind'].get('isotropic', {}))} | "
           f"{cell(v['by_kind'].get('anisotropic', {}))} |"
           for name, v in doc["visible_fraction"].items()]
    md += ["", "(medians, with the number of pairs in brackets)"]
    md += [""]
    if result["skipped"]:
        md += ["Skipped metrics: " + "; ".join(f"{k} ({v})" for k, v in
                                                result["skipped"].items()), ""]
    mpath = out_dir / "summary.md"
    mpath.write_text("\n".join(md))
    return jpath, mpath
