"""Time to build a direction table (primary + shadow rays + coverage), median of N runs.

    python bench/bench_tables.py [--surface surface2] [--repeat 3]

Prints, for several image sizes, the median wall time of the render (rays, frames, angles,
histogram bins), of the whole build (plus coverage statistics) and of writing the HDF5 file,
and the time per megapixel, so the growth with pixel count can be read off.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numba

from precompute.build import build_table
from precompute.recipes import shipped_recipes
from precompute.tables import write_table

SIZES = [(320, 240), (640, 480), (1280, 960), (1920, 1440)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--surface", default="surface2")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    recipe = shipped_recipes()[args.surface]
    build_table(recipe.with_size(32, 24))  # JIT warm-up (cached after the first run)
    print(f"surface {args.surface}, {numba.get_num_threads()} threads, median of {args.repeat}")
    print(f"{'size':>10s} {'build s':>9s} {'s/Mpx':>7s} {'write s':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        for w, h in SIZES:
            r = recipe.with_size(w, h)
            builds, writes = [], []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                table = build_table(r)
                builds.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                write_table(Path(tmp) / "t.h5", table)
                writes.append(time.perf_counter() - t0)
            b = statistics.median(builds)
            print(f"{w:>5d}x{h:<4d} {b:9.3f} {b / (w * h / 1e6):7.3f} "
                  f"{statistics.median(writes):8.3f}", flush=True)


if __name__ == "__main__":
    main()
