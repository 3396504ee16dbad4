"""Throughput of `tables optimize` (evaluations per second) and verification of the -opt recipes.

    python bench/bench_optimize.py                 # eval/s at 1280x960 and 640x480, 1 and 2 workers
    python bench/bench_optimize.py --verify        # coverage at 1280x960: paper recipes vs -opt
    python bench/bench_optimize.py --stacks FILE.h5 ...   # union coverage of stacks at 1280x960

The throughput figures time :func:`brdfdiff.precompute.optimize.optimize` itself (annealing,
proposals,
rendering, histogram, bookkeeping) after the worker processes are started and warm, so they are
what a long run sustains.  Target of issue 7: 30,000 evaluations at 1280x960 in one hour, i.e.
8.3 evaluations/s.  The machine is shared: the load average is printed with each figure.
"""

from __future__ import annotations

import argparse
import os
import time

from brdfdiff.infra.executors import make_executor
from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.optimize import OptimizeConfig, evaluate, optimize, param_space
from brdfdiff.precompute.optimize.evaluation import Task
from brdfdiff.precompute.recipes import SHIPPED, shipped_recipes


def throughput(family: str, width: int, height: int, workers: int, evaluations: int) -> float:
    grid = 256 if width * height >= 640 * 480 else 128
    cfg = OptimizeConfig(family=family, evaluations=evaluations, seed=0, width=width,
                         height=height, chains=4, grid=grid)
    space = param_space(family)
    surface, scene = space.values([0.5] * len(space.dims))
    warm = Task(family, surface, scene, 32, 24)
    with make_executor(workers) as ex:
        ex.map(evaluate, [warm] * max(1, workers))  # start and warm the workers
        t0 = time.perf_counter()
        res = optimize(cfg, ex, progress=False)
        wall = time.perf_counter() - t0
    return res.evaluations / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--family", default="surface2")
    ap.add_argument("--evaluations", type=int, default=8, help="per setting at 1280x960")
    ap.add_argument("--verify", action="store_true")
    ap.add_argument("--stacks", nargs="*")
    args = ap.parse_args()
    if args.verify:
        recipes = shipped_recipes()
        print(f"{'family':10s} {'paper %':>8s} {'dark':>6s} {'-opt %':>8s} {'dark':>6s}  "
              "(coverage_4d at 1280x960)")
        for fam in SHIPPED:
            row = [fam]
            for name in (fam, f"{fam}-opt"):
                if name not in recipes:
                    row += ["-", "-"]
                    continue
                t = build_table(recipes[name].with_size(1280, 960))
                row += [f"{100 * t.coverage_4d:.2f}", f"{t.dark_fraction:.3f}"]
            print(f"{row[0]:10s} {row[1]:>8s} {row[2]:>6s} {row[3]:>8s} {row[4]:>6s}", flush=True)
        return
    if args.stacks is not None:
        from brdfdiff.tables.stackfile import read_stack

        for path in args.stacks:
            views = read_stack(path, load_geometry=False)
            recipes = [v.attrs["recipe"] for v in views]
            from brdfdiff.tables.direction_table import Recipe
            from brdfdiff.tables.stackfile import stack_coverage

            tables = [build_table(Recipe.from_json(r).with_size(1280, 960)) for r in recipes]
            print(f"{path}: K={len(tables)} union coverage_4d at 1280x960 "
                  f"{100 * stack_coverage(tables):.2f} % (views "
                  + ", ".join(f"{100 * t.coverage_4d:.2f}" for t in tables) + ")", flush=True)
        return
    for width, height, n in ((1280, 960, args.evaluations), (640, 480, 2 * args.evaluations)):
        for workers in (1, 2):
            rate = throughput(args.family, width, height, workers, n)
            load = os.getloadavg()[0]
            print(f"{args.family} {width}x{height} workers={workers}: {rate:6.2f} evaluations/s "
                  f"({n} evaluations; load average {load:.1f}; 30,000 evaluations would take "
                  f"{30000 / rate / 3600:.1f} h)", flush=True)


if __name__ == "__main__":
    main()
