"""Which surface to compare on when none is named (brdfdiff.surface_choice): the figures.

For a set of analytic pairs (isotropic and anisotropic GGX, Beckmann, Ward, Phong against
fits), prints each candidate surface's visible_fraction (the blind-spot report: the share of
the pair's BRDF difference the surface sees, on the pair's domain) and the median time of a
compare with a cold test (a new test BRDF each call, the reference cached) relative to the
paper's surface2, at 640x480::

    python bench/bench_default_surface.py [--resolution 640x480] [--repeat 5]

The default of each domain is the candidate with the highest median visible_fraction among
those costing at most 2x surface2's compare.
"""

from __future__ import annotations

import argparse
import statistics
import time

import brdfdiff

ISO = [
    ({"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}},
     {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}),
    ({"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.1}},
     {"model": "beckmann", "params": {"alpha_x": 0.12, "alpha_y": 0.12}}),
    ({"model": "ggx", "params": {"alpha_x": 0.4, "alpha_y": 0.4}},
     {"model": "phong", "params": {}}),
]
ANISO = [
    ({"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.35}},
     {"model": "ggx", "params": {"alpha_x": 0.25, "alpha_y": 0.3}}),
    ({"model": "ward", "params": {}},
     {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.2}}),
    ({"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.3}},
     {"model": "beckmann", "params": {"alpha_x": 0.1, "alpha_y": 0.25}}),
]
CANDIDATES = {"isotropic": ["surface2", "waves-iso", "waves", "waves-iso-stack2"],
              "4d": ["surface2", "surface2-opt", "waves", "surface2-stack2", "waves-stack4"]}


def _cost_ms(pair, surface, size, repeat) -> float:
    ref, test = pair
    brdfdiff.compare(ref, test, surfaces=[surface], resolution=size)  # table, reference
    times = []
    for k in range(repeat):
        t = dict(test, params=dict(test["params"], f0=[0.04 + 0.001 * (k + 1)] * 3)) \
            if test["model"] == "ggx" else test
        t0 = time.perf_counter()
        brdfdiff.compare(ref, t, surfaces=[surface], resolution=size)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolution", default="640x480")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.resolution.split("x"))
    for domain, pairs in (("isotropic", ISO), ("4d", ANISO)):
        print(f"\n{domain} pairs ({len(pairs)}), {args.resolution}:")
        print(f"  {'surface':18s} {'visible (median)':>16s} {'per pair':>24s} {'cost':>8s}")
        base = None
        for s in CANDIDATES[domain]:
            vis = []
            for ref, test in pairs:
                r = brdfdiff.compare(ref, test, surfaces=[s], resolution=size, metrics=["rmse"])
                vis.append(r.surfaces[s].blind_spot.visible_fraction)
            cost = _cost_ms(pairs[0], s, size, args.repeat)
            base = base or cost
            print(f"  {s:18s} {statistics.median(vis):16.3f} "
                  f"{' '.join(f'{v:.3f}' for v in vis):>24s} {cost / base:7.2f}x")
        default = brdfdiff.compare(*pairs[0], resolution=size, metrics=["rmse"])
        print(f"  default chosen: {list(default.surfaces)} "
              f"({default.reproducibility['surface_choice']['domain']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
