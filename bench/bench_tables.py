"""Time to build a direction table (primary + shadow rays + coverage), median of N runs.

    python bench/bench_tables.py [--surface surface2] [--repeat 3]

Prints, for several image sizes, the median wall time of a whole build (primary and shadow
rays, frames, angles, histogram bins, coverage), the process CPU time it used (all threads;
steadier than wall time on a shared machine), the time per megapixel, and the time to write
the HDF5 file, so the growth with pixel count can be read off.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numba

from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.recipes import shipped_recipes
from brdfdiff.tables.schema import write_table

SIZES = [(320, 240), (640, 480), (1280, 960), (1920, 1440)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--surface", default="surface2")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    recipe = shipped_recipes()[args.surface]
    build_table(recipe.with_size(32, 24))  # JIT warm-up (cached after the first run)
    print(f"surface {args.surface}, {numba.get_num_threads()} threads, median of {args.repeat}")
    print(f"{'size':>10s} {'build s':>9s} {'cpu s':>7s} {'s/Mpx':>7s} {'write s':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        for w, h in SIZES:
            r = recipe.with_size(w, h)
            builds, cpus, writes = [], [], []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                c0 = time.process_time()
                table = build_table(r)
                builds.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
                t0 = time.perf_counter()
                write_table(Path(tmp) / "t.h5", table)
                writes.append(time.perf_counter() - t0)
            b = statistics.median(builds)
            print(f"{w:>5d}x{h:<4d} {b:9.3f} {statistics.median(cpus):7.3f} "
                  f"{b / (w * h / 1e6):7.3f} "
                  f"{statistics.median(writes):8.3f}", flush=True)


if __name__ == "__main__":
    main()
