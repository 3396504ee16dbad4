"""Blind-spot reports on both domains: which table or stack sees how much of a pair's difference.

Usage::

    /work/venv/bin/python bench/blindspot_domains.py [--tables DIR] [--resolution 640x480]
        [--pair ggx] [--samples 1] [NAME ...]

For a BRDF pair (default: GGX alpha 0.2 against 0.3, f0 1, the pair of issue 21) it prints,
per shipped table and stack (or the NAMEs given), ``coverage_4d``, ``coverage_iso`` and the
``visible_fraction`` of the pair's difference counted on the 13^4 onion cells of the 4D domain
and on the 1,183 cells of the isotropic domain (:mod:`brdfdiff.blindspot`), ranked by the
isotropic figure; then the domain_error of both domains at n = 1..4 samples per axis
(convergence) and the median cost of one domain integral per domain (the reference side
reused, as in a service).  Tables are built into ``--tables`` (default: the user cache) when
missing.
"""

from __future__ import annotations

import argparse
import statistics
import time

from brdfdiff import blindspot as bs
from brdfdiff.brdf import parse_material
from brdfdiff.table_store import TableStore

PAIRS = {
    "ggx": ({"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2, "f0": 1.0}},
            {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3, "f0": 1.0}}),
    "specular": ({"model": "ggx", "params": {"alpha_x": 0.05, "alpha_y": 0.05}},
                 {"model": "ggx", "params": {"alpha_x": 0.08, "alpha_y": 0.08}}),
    "lambert-ggx": ({"lobes": [{"model": "lambert", "params": {"albedo": 0.25}},
                               {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}]},
                    {"lobes": [{"model": "lambert", "params": {"albedo": 0.25}},
                               {"model": "ggx", "params": {"alpha_x": 0.25,
                                                           "alpha_y": 0.25}}]}),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--tables", default=None)
    ap.add_argument("--resolution", default="640x480")
    ap.add_argument("--pair", choices=sorted(PAIRS), default="ggx")
    ap.add_argument("--samples", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    size = tuple(int(v) for v in args.resolution.split("x"))
    ref, test = (parse_material(s) for s in PAIRS[args.pair])
    store = TableStore(args.tables)
    names = args.names or store.names()
    diffs = {d: bs.domain_difference(ref, test, args.samples, domain=d) for d in bs.DOMAINS}
    rows = []
    for name in names:
        table = store.get(name, size)
        vf = {d: diffs[d].report(bs.table_histograms(table, d)).visible_fraction
              for d in bs.DOMAINS}
        rows.append((name, len(getattr(table, "views", [])) or 1,
                     float(table.attrs["coverage_4d"]), float(table.attrs["coverage_iso"]),
                     float(table.attrs["dark_fraction"]), vf["4d"], vf["isotropic"]))
    rows.sort(key=lambda r: -r[6])
    print(f"pair {args.pair}: {ref.name} vs {test.name}, {args.resolution}, n = {args.samples}")
    print(f"{'table':18s} {'views':>5s} {'coverage_4d':>11s} {'coverage_iso':>12s} "
          f"{'dark':>6s} {'vf 4d':>7s} {'vf iso':>7s}")
    for name, k, c4, ci, dark, v4, vi in rows:
        print(f"{name:18s} {k:5d} {100 * c4:9.2f} % {100 * ci:10.2f} % {dark:6.3f} "
              f"{v4:7.3f} {vi:7.3f}")
    print("\ndomain_error by samples per axis n (change from the previous n)")
    for d in bs.DOMAINS:
        prev, cells = None, []
        for n in (1, 2, 3, 4):
            e = bs.domain_error(ref, test, n, domain=d)
            cells.append(f"n={n} {e:.5f}" + ("" if prev is None else
                                              f" ({100 * (e - prev) / e:+.2f} %)"))
            prev = e
        print(f"  {d:9s} " + ", ".join(cells))
    print(f"\ncost of one domain integral (reference side reused), ms, median of {args.repeat}")
    for d in bs.DOMAINS:
        side = bs.DomainReference.from_brdf(ref, args.samples, domain=d)
        bs.domain_difference(None, test, args.samples, reference_side=side, domain=d)
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            bs.domain_difference(None, test, args.samples, reference_side=side, domain=d)
            times.append(1e3 * (time.perf_counter() - t0))
        print(f"  {d:9s} {statistics.median(times):7.3f} ms (min {min(times):.3f})")


if __name__ == "__main__":
    main()
