"""Wall time of a 64-pair gate and a 2,000-evaluation optimization: local path vs Dask workers.

Gate: 64 pairs, each a UTIA-tabulated anisotropic GGX against a resampled copy (step 7.5 + k/2
degrees, so every pair is different work), on surface2 at 160x120 with delta_e2000/ssim and
per-pixel rules, through :func:`brdfdiff.gate.runner.run_gate`.  Optimization: ``surface1``,
2,000 evaluations, 4 chains, seed 0, search size 64x48 (``--width/--height``), through
:func:`brdfdiff.precompute.optimize.optimize`.

Rows: the local path with 1 and 2 worker processes (``--workers``; process start-up included)
and a ``distributed.LocalCluster`` on loopback with 1 and 2 worker processes of 1 thread each
(``--scheduler``; cluster start-up excluded, the workers' imports warmed by one tiny task, the
data scatter included).  Every Dask result is checked equal to the local one.

Usage::

    python bench/bench_scale.py [--pairs 64] [--evaluations 2000] [--width 64 --height 48]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_gate import _materials  # noqa: E402  (the same 64 UTIA pairs as the gate bench)


def _warm(_):
    import brdfdiff.gate.runner  # noqa: F401
    import brdfdiff.precompute.optimize  # noqa: F401

    return 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=64)
    ap.add_argument("--resolution", default="160x120")
    ap.add_argument("--evaluations", type=int, default=2000)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--height", type=int, default=48)
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["BRDFDIFF_TABLES"] = str(tmp / "tables")
        from distributed import Client, LocalCluster

        from brdfdiff.gate.config import GateConfig
        from brdfdiff.gate.executor import make_executor as gate_executor
        from brdfdiff.gate.pairing import single_pair
        from brdfdiff.gate.runner import run_gate
        from brdfdiff.gate.thresholds import Rules
        from brdfdiff.infra.executors import DaskExecutor, default_workers, make_executor
        from brdfdiff.precompute.optimize import OptimizeConfig, optimize

        files = _materials(tmp, args.pairs)
        rules = Rules(fail_above={"delta_e2000": 1.0}, fail_below={"ssim": 0.98},
                      pixel_fail=2.0, pixel_fail_percent=1.0, pixel_hardfail=10.0)
        config = GateConfig(pairs=tuple(
            single_pair(str(r), str(t), f"pair{i:03d}", {"resolution": (w, h), "rules": rules})
            for i, (r, t) in enumerate(files)))
        run_gate(GateConfig(pairs=config.pairs[:1]))  # build the table, warm numba caches
        cfg = OptimizeConfig(family="surface1", evaluations=args.evaluations, seed=0,
                             width=args.width, height=args.height, chains=4)
        optimize(OptimizeConfig(family="surface1", evaluations=8, width=args.width,
                                height=args.height), progress=False)

        def gate(ex):
            t0 = time.perf_counter()
            rep = run_gate(config, ex)
            return time.perf_counter() - t0, [[s.metrics for s in p.surfaces] for p in rep.pairs]

        def opt(ex):
            t0 = time.perf_counter()
            res = optimize(cfg, ex, progress=False)
            return time.perf_counter() - t0, res.fingerprint()

        rows = []
        ref_gate = ref_opt = None
        for k in (1, 2):
            with gate_executor(k, args.pairs) as ex:
                tg, g = gate(ex)
            with make_executor(k) as ex:
                to, o = opt(ex)
            ref_gate = ref_gate or g
            ref_opt = ref_opt or o
            assert g == ref_gate and o == ref_opt, "local results differ between worker counts"
            rows.append((f"local, --workers {k}", tg, to))
        for k in (1, 2):
            with LocalCluster(n_workers=k, threads_per_worker=1, processes=True,
                              host="127.0.0.1", dashboard_address=None, silence_logs=40,
                              local_directory=str(tmp / "dask")) as cl, \
                    Client(cl, set_as_default=False) as client:
                client.wait_for_workers(k)
                ex = DaskExecutor(client)
                ex.map(_warm, range(4 * k))
                tg, g = gate(ex)
                to, o = opt(ex)
                assert g == ref_gate, "Dask gate result differs from the local one"
                assert o == ref_opt, "Dask optimization differs from the local one"
                rows.append((f"Dask LocalCluster, {k} worker(s)", tg, to))

        print(f"bench_scale: {platform.processor() or 'cpu'}, {default_workers()} usable cores, "
              f"python {platform.python_version()}")
        print(f"gate: {args.pairs} pairs, surface2 at {w}x{h}; optimize: surface1, "
              f"{args.evaluations} evaluations, 4 chains, search size {args.width}x{args.height}")
        print(f"{'executor':34s} {'gate s':>8s} {'pairs/s':>8s} {'optimize s':>11s} "
              f"{'eval/s':>8s}")
        for label, tg, to in rows:
            print(f"{label:34s} {tg:8.2f} {args.pairs / tg:8.2f} {to:11.2f} "
                  f"{args.evaluations / to:8.1f}", flush=True)


if __name__ == "__main__":
    main()
