"""compare_batch against a loop of compare: one reference, 20 tests, in this process.

    python bench/bench_batch_api.py [--tests 20] [--rounds 3] [--resolution 640x480]
                                    [--surface NAME ...] [--tables DIR]

Per round, one GGX reference and ``--tests`` GGX tests (roughness 0.2 to 0.4; default
metrics, blind-spot report on, the engine's default surfaces unless ``--surface`` names some):

* ``compare_batch``: :func:`brdfdiff.compare_batch` with a fresh, empty reference cache, so
  the reference is shaded and prepared once, in the timed call;
* ``compare, cold``: ``--tests`` calls of :func:`brdfdiff.compare` with the engine's reference
  cache emptied before each call: every call shades and prepares the reference, as with
  ``ReferenceCache(0)`` (a cache that is off, or full of other references);
* ``compare, default cache``: the same calls with the default cache (256 MiB) emptied once,
  before the first: the first call prepares the reference and the others find it, which is
  what a loop of ``compare`` in a fresh process gets (the issue's baseline: a user's loop);
* ``compare, default cache, 1 thread``: the same loop with numba held to one thread
  (``numba.set_num_threads(1)``): against the loop above, the parallel efficiency of one
  compare on numba's threads; against the batch, what comparing tests side by side adds.

The four alternate within each round (the machine's load varies between rounds).  Tables are
built and kernels loaded before the first round.  Prints the median seconds of each, the
ratios and the load average; checks that every row of the batch equals the single compare's
metrics.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

import numba

import brdfdiff
from brdfdiff.engine import batch_workers, default_reference_cache
from brdfdiff.reference_cache import ReferenceCache
from brdfdiff.table_store import TableStore

REFERENCE = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.25, "f0": 0.05}}


def tests_of(n: int) -> list[dict]:
    return [{"model": "ggx", "params": {"alpha_x": 0.2 + 0.2 * (k + 1) / n, "alpha_y": 0.25,
                                        "f0": 0.05}} for k in range(n)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tests", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--resolution", default=None, help="WxH (default: each recipe's)")
    ap.add_argument("--surface", action="append", help="surface (repeatable; default: the "
                    "engine's)")
    ap.add_argument("--tables", help="table directory (default: a temporary one)")
    args = ap.parse_args(argv)
    store = TableStore(args.tables or tempfile.mkdtemp(prefix="bench-batch-api-"))
    tests = tests_of(args.tests)
    opts = {"surfaces": args.surface, "resolution": args.resolution, "tables": store}
    brdfdiff.compare_batch(REFERENCE, tests[:2], **opts)  # tables, kernels, imports
    cache = default_reference_cache()

    def batch():
        return brdfdiff.compare_batch(REFERENCE, tests, reference_cache=ReferenceCache(),
                                      progress=False, **opts)

    def cold():
        out = []
        for t in tests:
            cache.clear()
            out.append(brdfdiff.compare(REFERENCE, t, **opts))
        return out

    def warm():
        cache.clear()
        return [brdfdiff.compare(REFERENCE, t, **opts) for t in tests]

    def one_thread():
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            return warm()
        finally:
            numba.set_num_threads(threads)

    times: dict[str, list[float]] = {"batch": [], "cold": [], "warm": [], "warm1": []}
    last: dict = {}
    load0 = os.getloadavg()[0]
    for _ in range(args.rounds):
        for name, fn in (("batch", batch), ("cold", cold), ("warm", warm),
                         ("warm1", one_thread)):
            t0 = time.perf_counter()
            last[name] = fn()
            times[name].append(time.perf_counter() - t0)
    singles = {(k, s): dict(v.metrics) for k, r in enumerate(last["cold"])
               for s, v in r.surfaces.items()}
    for row in last["batch"].to_records():
        got = {m: row[m] for m in last["batch"].metrics if row[m] is not None}
        if got != singles[(row["index"], row["surface"])]:
            print(f"MISMATCH: test {row['index']} {row['surface']}", file=sys.stderr)
            return 1
    med = {k: statistics.median(v) for k, v in times.items()}
    surfaces = sorted({s for r in last["batch"].results for s in r.surfaces})
    size = {t["width"] for r in last["batch"].results for t in
            (s.table for s in r.surfaces.values())}
    print(f"one reference, {args.tests} tests, surfaces {', '.join(surfaces)} "
          f"({'/'.join(str(w) for w in sorted(size))} px wide), default metrics, blind spot "
          f"on; median of {args.rounds} rounds; numba {numba.get_num_threads()} threads, "
          f"{batch_workers()} batch workers; load average "
          f"{load0:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"  compare_batch (reference once, 2 at once) {med['batch']:7.3f} s")
    print(f"  {args.tests} x compare, cold reference each  {med['cold']:7.3f} s   "
          f"ratio {med['cold'] / med['batch']:.2f}x")
    print(f"  {args.tests} x compare, default cache        {med['warm']:7.3f} s   "
          f"ratio {med['warm'] / med['batch']:.2f}x")
    print(f"  {args.tests} x compare, default cache, 1 thread {med['warm1']:6.3f} s   "
          f"ratio {med['warm1'] / med['batch']:.2f}x   (parallel efficiency of compare: "
          f"{med['warm1'] / med['warm'] / numba.get_num_threads():.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
