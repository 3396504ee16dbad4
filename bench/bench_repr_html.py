"""Size and time of the notebook display of a comparison (``CompareResult._repr_html_``).

    python bench/bench_repr_html.py [--tables DIR] [--repeat 9] [--resolution 640x480]

Compares GGX alpha 0.2 with alpha 0.3 on surface2 and waves at 640 x 480 with every
difference map (delta_e2000, ssim, flip, abs_diff), then times ``result._repr_html_()``
(:func:`brdfdiff.notebook.results.compare_html`: thumbnails of both renders, the maps and the
blind-spot picture as inline PNGs, under the byte budget of :data:`brdfdiff.notebook.html.options`)
and prints its size and the median time over ``--repeat`` calls (no picture is kept between
calls: each one draws and encodes every image anew).  The issue's bounds: at most 1 MB and
0.5 s.

The tables are read from ``--tables`` (default ``$BRDFDIFF_TABLES`` or the user cache) and
built there on first use (a minute or two at 640 x 480 on two cores).
"""

from __future__ import annotations

import argparse
import statistics
import time

GGX_A = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
GGX_B = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}
MAX_BYTES = 1_000_000
MAX_SECONDS = 0.5


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tables", default=None, help="table directory")
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--resolution", default="640x480")
    args = ap.parse_args()

    import brdfdiff
    from brdfdiff.maps import MAP_NAMES
    from brdfdiff.notebook.html import options
    from brdfdiff.table_store import TableStore

    store = TableStore(args.tables)
    t0 = time.perf_counter()
    result = brdfdiff.compare(GGX_A, GGX_B, surfaces=["surface2", "waves"],
                              maps=list(MAP_NAMES), resolution=args.resolution, tables=store)
    print(f"compare (tables in {store.directory}): {time.perf_counter() - t0:.2f} s")
    result._repr_html_()  # warm: imports, colormap LUTs, numba kernels
    times, sizes = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        doc = result._repr_html_()
        times.append(time.perf_counter() - t0)
        sizes.append(len(doc.encode()))
    median = statistics.median(times)
    size = sizes[-1]
    images = doc.count("data:image/png;base64,")
    shrunk = "shrunk" in doc or "left out" in doc
    print(f"CompareResult._repr_html_ at {args.resolution}, 2 surfaces, maps "
          f"{', '.join(MAP_NAMES)}: {size:,} bytes ({images} images"
          f"{', budget note present' if shrunk else ''}; max_bytes {options.max_bytes:,}, "
          f"thumbnail_side {options.thumbnail_side})")
    print(f"median {1e3 * median:.1f} ms over {args.repeat} runs (min {1e3 * min(times):.1f}, "
          f"max {1e3 * max(times):.1f})")
    ok = size <= MAX_BYTES and median <= MAX_SECONDS
    print(f"bounds (<= {MAX_BYTES:,} bytes, <= {MAX_SECONDS} s): {'ok' if ok else 'EXCEEDED'}")


if __name__ == "__main__":
    main()
