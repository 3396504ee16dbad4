"""Best coverage against wall time of committed search logs (the plots of docs/optimizer.md).

    python bench/optimizer_plots.py tables/optimize-logs/waves.log.json \\
        tables/optimize-logs/waves-stack4.log.json tables/optimize-logs/waves-stack8.log.json \\
        --out docs/optimizer-progress.png

A log is what ``brdfdiff tables optimize`` writes (``NAME.log.json``): its ``trace`` has one row
per evaluation (the best score so far among them) and its ``timeline`` the evaluations done and
the elapsed seconds after every round.  For each log this prints the evaluations, the wall
time, the evaluations per second and the time at which the best score first reached each of
``--targets`` (fractions), and draws the best score at the search size against wall time.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def progress(log: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(evaluations, elapsed seconds, best score so far) after every round of a search log."""
    fields = log["trace_fields"]
    col = fields.index("best_score")
    best = np.array([np.nan if row[col] is None else row[col] for row in log["trace"]], float)
    timeline = np.array(log.get("timeline") or [], float)
    if timeline.size == 0:
        raise SystemExit("log has no timeline (written before brdfdiff recorded wall times)")
    evals = timeline[:, 0].astype(int)
    return evals, timeline[:, 1], best[np.clip(evals - 1, 0, best.size - 1)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("logs", nargs="+")
    ap.add_argument("--out", help="PNG to write")
    ap.add_argument("--targets", nargs="*", type=float, default=[0.20, 0.27, 0.30, 0.60, 0.80])
    args = ap.parse_args()
    curves = []
    for path in args.logs:
        log = json.loads(Path(path).read_text())
        evals, secs, best = progress(log)
        cfg = log["config"]
        size = f"{cfg['width']}x{cfg['height']}"
        name = Path(path).name.removesuffix(".log.json")
        print(f"{name}: {evals[-1]} evaluations in {secs[-1]:.0f} s "
              f"({evals[-1] / secs[-1]:.2f} eval/s at {size}); best score {best[-1]:.4f}")
        for target in args.targets:
            hit = np.nonzero(best >= target)[0]
            when = (f"{secs[hit[0]]:.0f} s ({evals[hit[0]]} evaluations)" if hit.size
                    else "not reached")
            print(f"  best >= {100 * target:.0f} % at {size}: {when}")
        curves.append((name, size, secs, best))
    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
        for name, size, secs, best in curves:
            ax.plot(secs / 60.0, 100 * best, label=f"{name} (search at {size})")
        ax.set_xlabel("wall time [min] (2 worker processes, 2-core machine)")
        ax.set_ylabel("best coverage_4d at the search size [%]")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.savefig(args.out, dpi=100)
        plt.close(fig)
        print(f"-> {args.out}")


if __name__ == "__main__":
    main()
