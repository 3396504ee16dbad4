"""Cost and convergence of the blind-spot report (:mod:`brdfdiff.blindspot`).

Usage::

    /work/venv/bin/python bench/bench_blindspot.py [--repeat 30] [--no-convergence]
        [--max-n 4]

Prints, at the default density, the median (and minimum) wall time per compare of
``blind_spot`` for an analytic pair (GGX alpha 0.2 vs 0.3) and a measured pair (a MERL file of
GGX alpha 0.2 vs the analytic GGX alpha 0.3), with the reference evaluated every time and with a
reused :class:`~brdfdiff.blindspot.DomainReference`; then ``domain_error`` (and
``visible_fraction`` on surface2) at n = 1, 2, ... per axis for two GGX pairs and both measures,
with the relative change from n to 2n.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from brdfdiff import blindspot as bs
from brdfdiff.brdf import load_brdf, parse_material, write_merl
from brdfdiff.table_store import TableStore


def ggx(alpha: float):
    return parse_material({"model": "ggx", "params": {"alpha_x": alpha, "alpha_y": alpha}})


def timed(fn, repeat: int) -> tuple[float, float]:
    fn()  # warm-up (numba compilation, sample cache)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times), 1e3 * min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--no-convergence", action="store_true")
    ap.add_argument("--max-n", type=int, default=4, help="largest n of the convergence table")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="bench-blindspot-"))
    hist = TableStore(tmp).get("surface2", (640, 480)).data["onion_histogram"]
    seen = bs.seen_cells(hist)
    n = bs.DEFAULT_SAMPLES_PER_AXIS
    t0 = time.perf_counter()
    bs.domain_samples(n)
    print(f"default samples_per_axis = {n} ({n**4} samples per cell, "
          f"{bs.domain_samples(n).size:,} pairs); sample cache built in "
          f"{1e3 * (time.perf_counter() - t0):.0f} ms (once per process)")

    write_merl(tmp / "ggx02.binary", ggx(0.2))
    merl = load_brdf(tmp / "ggx02.binary")
    pairs = {"analytic GGX 0.2 vs GGX 0.3": (ggx(0.2), ggx(0.3)),
             "measured MERL(GGX 0.2) vs GGX 0.3": (merl, ggx(0.3)),
             "analytic GGX 0.3 vs MERL(GGX 0.2)": (ggx(0.3), merl)}
    print(f"\ncost per compare (ms, median / min of {args.repeat}), surface2 seen cells:")
    for label, (ref, test) in pairs.items():
        for measure in bs.MEASURES:
            full = timed(lambda r=ref, t=test, m=measure: bs.blind_spot(r, t, seen, measure=m),
                         args.repeat)
            side = bs.DomainReference.from_brdf(ref, n, measure)
            reuse = timed(lambda t=test, m=measure, sd=side: bs.blind_spot(
                None, t, seen, measure=m, reference_side=sd), args.repeat)
            print(f"  {label:36s} {measure:14s} full {full[0]:6.1f} / {full[1]:5.1f}   "
                  f"reused reference {reuse[0]:6.1f} / {reuse[1]:5.1f}")
    diff = bs.domain_difference(ggx(0.2), ggx(0.3))
    rep = timed(lambda: diff.report(seen), args.repeat)
    print(f"  report of one more surface from a DomainDifference: {rep[0]:.2f} / {rep[1]:.2f}")

    if args.no_convergence:
        return
    print("\nconvergence: domain_error (visible_fraction on surface2) at n per axis; "
          "change = |e(n) - e(n/2)| / e(n)")
    for a, b in ((0.2, 0.3), (0.05, 0.08)):
        for measure in bs.MEASURES:
            prev = {}
            cells = []
            for k in range(1, args.max_n + 1):
                t0 = time.perf_counter()
                r = bs.blind_spot(ggx(a), ggx(b), seen, k, measure)
                dt = time.perf_counter() - t0
                prev[k] = r.domain_error
                change = ""
                if k % 2 == 0:
                    change = f" [{100 * abs(r.domain_error - prev[k // 2]) / r.domain_error:.2f} %]"
                cells.append(f"n={k}: {r.domain_error:.4f} ({r.visible_fraction:.4f}){change}"
                             f" {dt:.1f}s")
            print(f"  GGX {a} vs {b} {measure:14s} " + "; ".join(cells))


if __name__ == "__main__":
    main()
