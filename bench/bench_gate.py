"""Wall time of ``brdfdiff check`` for 1, 8 and 32 pairs with 1 and 2 workers.

Each pair compares a UTIA-tabulated anisotropic GGX with a resampled copy (step 7.5 + k degrees,
so every pair is different work) on surface2 at a small resolution (default 160x120; the
default metric set plus delta_e2000 rules and the per-pixel rule).  Timings go through
:func:`brdfdiff.gate.runner.run_gate` with the executor of ``--workers`` (process pool start-up
included), tables pre-built, numba caches warm.

Usage::

    python bench/bench_gate.py [--resolution 160x120] [--pairs 1,8,32] [--workers 1,2]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path


def _materials(d: Path, n: int) -> list[tuple[Path, Path]]:
    from brdfdiff.brdf import degrade_file, load_brdf, write_utia

    ref = d / "ref.bin"
    write_utia(ref, load_brdf({"model": "ggx",
                               "params": {"alpha_x": 0.08, "alpha_y": 0.3, "f0": 0.9}}))
    out = []
    for i in range(n):
        test = d / f"test_{i:03d}.bin"
        degrade_file(ref, test, "resampling", 7.5 + 0.5 * (i + 1))
        out.append((ref, test))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="160x120")
    ap.add_argument("--pairs", default="1,8,32")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--repeat", type=int, default=1, help="best of N runs")
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))
    counts = [int(v) for v in args.pairs.split(",")]
    workers = [int(v) for v in args.workers.split(",")]

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["BRDFDIFF_TABLES"] = str(tmp / "tables")
        from brdfdiff.gate.config import GateConfig
        from brdfdiff.gate.executor import default_workers, make_executor
        from brdfdiff.gate.pairing import single_pair
        from brdfdiff.gate.runner import run_gate
        from brdfdiff.gate.thresholds import Rules

        files = _materials(tmp, max(counts))
        rules = Rules(fail_above={"delta_e2000": 1.0}, fail_below={"ssim": 0.98},
                      pixel_fail=2.0, pixel_fail_percent=1.0, pixel_hardfail=10.0)

        def config(n):
            return GateConfig(pairs=tuple(
                single_pair(str(r), str(t), f"pair{i:03d}",
                            {"resolution": (w, h), "rules": rules})
                for i, (r, t) in enumerate(files[:n])))

        run_gate(config(1))  # build the table, warm numba caches
        print(f"brdfdiff check bench: surface2 at {w}x{h}, {platform.processor() or 'cpu'}, "
              f"{default_workers()} usable cores, python {platform.python_version()}")
        print(f"{'pairs':>5s} {'workers':>7s} {'wall s':>8s} {'s/pair':>8s} {'fail':>5s}")
        for n in counts:
            for k in workers:
                best = float("inf")
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    rep = run_gate(config(n), make_executor(k, n))
                    best = min(best, time.perf_counter() - t0)
                print(f"{n:5d} {k:7d} {best:8.2f} {best / n:8.3f} {rep.counts()['fail']:5d}",
                      flush=True)


if __name__ == "__main__":
    main()
