"""The two parts of a table build, timed apart: the ray caster and the coverage statistics.

    python bench/bench_render_parts.py [WIDTH HEIGHT]      # default 640 480, surface2

Prints the median over 9 runs of ``render_directions`` (primary and shadow rays, frames,
angles, per-pixel bins) and of ``table_statistics`` (onion, theta_h/theta_d and isotropic
histograms), after one untimed run of each.  Run it beside the code before a change (the same
script with another checkout first on PYTHONPATH) and alternate the two: the machine drifts.
"""

from __future__ import annotations

import statistics
import sys
import time

from brdfdiff.precompute.build import table_statistics
from brdfdiff.precompute.recipes import shipped_recipes
from brdfdiff.precompute.render import render_directions
from brdfdiff.precompute.surfaces import resolve_surface_params, surface_spec


def main() -> None:
    w, h = (int(v) for v in sys.argv[1:3]) if len(sys.argv) >= 3 else (640, 480)
    r = shipped_recipes()["surface2"].with_size(w, h)
    spec = surface_spec(r.surface)
    _, packed = resolve_surface_params(r.surface, r.surface_params)
    cam, light = r.scene.camera(r.fov_deg), r.scene.light()

    def render():
        return render_directions(spec.kind, packed, cam, light, w, h, r.tangent_field)

    table_statistics(render())
    rt, st = [], []
    for _ in range(9):
        t0 = time.perf_counter()
        img = render()
        t1 = time.perf_counter()
        table_statistics(img)
        rt.append(t1 - t0)
        st.append(time.perf_counter() - t1)
    print(f"{w}x{h} render {1e3 * statistics.median(rt):.1f} ms  "
          f"statistics {1e3 * statistics.median(st):.1f} ms")


if __name__ == "__main__":
    main()
