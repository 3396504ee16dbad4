"""Benchmark BRDF evaluation at 307,200 random directions (one 640 x 480 direction table).

Prints median-of-N wall times of ``evaluate()`` for (a) anisotropic GGX, (b) a UTIA table,
(c) a MERL table (written with our writers into a temporary directory), an RGL ``.bsdf``
tabulation (informative, no target), and a plain-numpy
anisotropic GGX as the baseline, for float64 and float32 angle arrays.

Usage: ``PYTHONPATH=. python bench/bench_brdf.py [--repeats 30] [--seed 0]``
Targets (2-core machine): GGX <= 10 ms, UTIA and MERL <= 25 ms.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np

from brdfdiff.brdf import (
    parse_material,
    read_merl,
    read_rgl,
    read_utia,
    tabulate_microfacet_rgl,
    write_merl,
    write_utia,
)

N = 640 * 480


def numpy_ggx(ti, pi_, to, po, ax, ay, f0):
    """Reference anisotropic GGX (same formula as brdfdiff.brdf.models.GGX), plain numpy."""
    ix, iy, iz = np.sin(ti) * np.cos(pi_), np.sin(ti) * np.sin(pi_), np.cos(ti)
    ox, oy, oz = np.sin(to) * np.cos(po), np.sin(to) * np.sin(po), np.cos(to)
    hx, hy, hz = ix + ox, iy + oy, iz + oz
    inv = 1 / np.sqrt(hx * hx + hy * hy + hz * hz)
    hx, hy, hz = hx * inv, hy * inv, hz * inv
    cos_d = np.clip(ix * hx + iy * hy + iz * hz, 0, 1)
    q = hx * hx / ax**2 + hy * hy / ay**2 + hz * hz
    d = 1 / (np.pi * ax * ay * q * q)
    si = np.sqrt(iz * iz + ax**2 * ix * ix + ay**2 * iy * iy)
    so = np.sqrt(oz * oz + ax**2 * ox * ox + ay**2 * oy * oy)
    scale = d / np.maximum(2 * (oz * si + iz * so), 1e-30)
    scale = np.where((ti < np.pi / 2) & (to < np.pi / 2), scale, 0.0)
    f = np.asarray(f0)[None, :] + (1 - np.asarray(f0))[None, :] * ((1 - cos_d) ** 5)[:, None]
    return (f * scale[:, None]).astype(np.float32)


def median_ms(func, repeats):
    func()  # compile / warm caches
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        func()
        times.append(time.perf_counter() - t)
    return 1e3 * statistics.median(times), 1e3 * min(times)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    angles64 = [rng.uniform(0, np.pi / 2, N), rng.uniform(0, 2 * np.pi, N),
                rng.uniform(0, np.pi / 2, N), rng.uniform(0, 2 * np.pi, N)]
    angles32 = [a.astype(np.float32) for a in angles64]
    ggx = parse_material({"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.4,
                                                     "f0": [0.9, 0.6, 0.3]}})
    iso = parse_material({"lobes": [{"model": "lambert", "params": {"albedo": 0.3}},
                                    {"model": "ggx", "params": {"alpha_x": 0.2,
                                                                "alpha_y": 0.2}}]})
    with tempfile.TemporaryDirectory() as tmp:
        write_utia(os.path.join(tmp, "aniso.bin"), ggx)
        write_merl(os.path.join(tmp, "iso.binary"), iso)
        tabulate_microfacet_rgl(os.path.join(tmp, "ggx_rgb.bsdf"), iso, 0.2, 0.2)
        utia = read_utia(os.path.join(tmp, "aniso.bin"))
        merl = read_merl(os.path.join(tmp, "iso.binary"))
        rgl = read_rgl(os.path.join(tmp, "ggx_rgb.bsdf"))

    try:
        import numba
        threads = numba.get_num_threads()
    except Exception:  # pragma: no cover
        threads = "?"
    print(f"brdf evaluate() at {N} random directions; median / min of {args.repeats} runs; "
          f"{os.cpu_count()} CPUs, numba threads {threads}")
    cases = [("numpy baseline: anisotropic GGX", lambda a: numpy_ggx(*a, 0.1, 0.4,
                                                                      [0.9, 0.6, 0.3])),
             ("(a) anisotropic GGX (numba)", lambda a: ggx.evaluate(*a)),
             ("(b) UTIA table", lambda a: utia.evaluate(*a)),
             ("(c) MERL table", lambda a: merl.evaluate(*a)),
             ("(extra) RGL .bsdf (no target)", lambda a: rgl.evaluate(*a))]
    for label, func in cases:
        for dtype, angles in (("float64", angles64), ("float32", angles32)):
            med, best = median_ms(lambda f=func, a=angles: f(a), args.repeats)
            print(f"  {label:34s} {dtype}: median {med:7.2f} ms   min {best:7.2f} ms")
    ref = numpy_ggx(*angles64, 0.1, 0.4, [0.9, 0.6, 0.3])
    got = ggx.evaluate(*angles64)
    print(f"  numba vs numpy GGX: max relative difference "
          f"{float(np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-6))):.2e}")


if __name__ == "__main__":
    main()
