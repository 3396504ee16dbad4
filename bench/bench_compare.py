"""Shading and full-compare timings on the shipped surface2 table at 640 x 480.

    python bench/bench_compare.py [--repeat 15]

Prints the median time to shade the table with (a) anisotropic GGX, (b) a UTIA table,
(c) a MERL table, beside Lambert shading (the cost floor: gather, one multiply, scatter), and
the median time of a full compare (shade both BRDFs, then rmse, psnr, delta_e2000, ssim,
c_ssim), with its parts: once with the reference cache off (both BRDFs shaded and converted on
every call) and once with it on (the repeated reference is reused; the test is not).  Last, an
isotropic pair (Lambert + GGX lobes) compared with its blind-spot report on the 4D domain and on
the isotropic domain (``blind_spot_domain``; skipped by code that predates the option): the
median full compare and the median of its blind-spot part.  And the cost of re-creating a
released result's images (``images_only``: renders, every map, the blind spot, no metric)
against the full compare with every map.
Measured BRDF files are written with our own writers into a temporary directory.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numba

from brdfdiff.brdf import parse_material, read_merl, read_utia, write_merl, write_utia
from brdfdiff.engine import compare
from brdfdiff.maps import MAP_NAMES
from brdfdiff.reference_cache import ReferenceCache
from brdfdiff.shading import shade
from brdfdiff.table_store import TableStore

GGX = {"model": "ggx", "params": {"alpha_x": 0.08, "alpha_y": 0.3, "f0": 0.9}}
GGX_B = {"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.3, "f0": 0.9}}
ISO = {"lobes": [{"model": "lambert", "params": {"albedo": [0.3, 0.2, 0.1]}},
                 {"model": "ggx", "params": {"alpha_x": 0.15, "alpha_y": 0.15, "f0": 0.04}}]}
ISO_B = {"lobes": [{"model": "lambert", "params": {"albedo": [0.3, 0.2, 0.1]}},
                   {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2, "f0": 0.04}}]}


def median_ms(fn, repeat):
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    # the heap tuning of the brdfdiff command and service (a library caller opts in; the code
    # before that change did it inside its first compare), so both measure the service's path
    from brdfdiff.infra.allocator import tune_allocator

    tune_allocator()
    store = TableStore()
    st = store.shading("surface2")
    print(f"surface2 {st.shape[1]}x{st.shape[0]}, {st.index.size} lit pixels, "
          f"{numba.get_num_threads()} threads, median of {args.repeat}")
    with tempfile.TemporaryDirectory() as tmp:
        aniso = parse_material(GGX)
        utia_path = Path(tmp) / "aniso.bin"
        write_utia(utia_path, aniso)
        merl_path = Path(tmp) / "iso.binary"
        write_merl(merl_path, parse_material(ISO))
        brdfs = {
            "lambert (floor)": parse_material({"model": "lambert", "params": {"albedo": 0.5}}),
            "(a) ggx anisotropic": aniso,
            "(b) UTIA table": read_utia(utia_path),
            "(c) MERL table": read_merl(merl_path),
        }
        for label, b in brdfs.items():
            print(f"shade {label:22s} {median_ms(lambda b=b: shade(b, st), args.repeat):7.2f} ms")
    ref, test = parse_material(GGX), parse_material(GGX_B)
    # blind_spot off: the image comparison alone (what this bench measured before the
    # blind-spot report existed); on: the default compare, with its whole-domain integral
    for blind_spot in (False, True):
        for label, cache in (("cold reference (cache off)", ReferenceCache(0)),
                             ("cached reference", ReferenceCache())):
            def run(cache=cache, blind_spot=blind_spot):
                return compare(ref, test, surfaces=["surface2"], store=store,
                               reference_cache=cache, blind_spot=blind_spot)

            total = median_ms(run, args.repeat)
            parts = run().surfaces["surface2"]
            what = "shade + rmse, psnr, delta_e2000, ssim, c_ssim" + (
                " + blind spot" if blind_spot else "")
            print(f"full compare, {label} ({what}): {total:.1f} ms")
            print("  last run parts (ms): " + ", ".join(f"{k} {v:.1f}" for k, v in
                                                     parts.timings_ms.items()))
    # a released result's images (the service's _rebuild): renders, every map and the blind
    # spot without the metrics, against the compare that made them
    for images_only in (False, True):
        cache = ReferenceCache()

        def run_images(images_only=images_only, cache=cache):
            return compare(ref, test, surfaces=["surface2"], store=store, maps=list(MAP_NAMES),
                           reference_cache=cache, images_only=images_only)

        try:
            total = median_ms(run_images, args.repeat)
        except TypeError:  # the code before images_only existed
            print("images only (renders, maps, blind spot; no metrics): not available")
            continue
        what = ("images only (renders, maps, blind spot; no metrics)" if images_only else
                "full compare with every map (metrics, renders, maps, blind spot)")
        print(f"{what}, cached reference: {total:.1f} ms")
    iso_ref, iso_test = parse_material(ISO), parse_material(ISO_B)
    for domain in ("4d", "isotropic"):
        cache = ReferenceCache()
        parts = []

        def run_iso(domain=domain, cache=cache, parts=parts):
            r = compare(iso_ref, iso_test, surfaces=["surface2"], store=store,
                        reference_cache=cache, blind_spot_domain=domain)
            parts.append(r.surfaces["surface2"].timings_ms["blind_spot"])

        try:
            total = median_ms(run_iso, args.repeat)
        except TypeError:  # the code before blind_spot_domain existed
            print(f"isotropic pair, blind spot on the {domain} domain: not available")
            continue
        print(f"isotropic pair, cached reference, blind spot on the {domain} domain: full "
              f"compare {total:.1f} ms, blind_spot part {statistics.median(parts[1:]):.2f} ms")


if __name__ == "__main__":
    main()
