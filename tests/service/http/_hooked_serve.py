"""``brdfdiff serve`` with test hooks that hold one phase open by construction.

Run as ``python _hooked_serve.py SERVE-ARGS...``.  ``BRDFDIFF_TEST_HOLD`` names the phases to
hold, comma separated, each ``phase=seconds``:

* ``build``: every table build first sleeps that long;
* ``compare``: every compare job of ``POST /v1/compare`` first sleeps that long;
* ``kernels``: the in-process kernel warm-up sleeps that long instead of compiling
  (``kernels=0`` skips it).

On entering a held phase the hook creates ``$BRDFDIFF_TEST_MARKERS/<phase>-<n>`` so a test
knows, without guessing at timing, that the server is in that phase.  Everything else is the
real ``brdfdiff serve``.
"""

from __future__ import annotations

import itertools
import os
import sys
import time
from pathlib import Path

_COUNT = itertools.count()


def _mark(phase: str) -> None:
    d = Path(os.environ["BRDFDIFF_TEST_MARKERS"])
    (d / f"{phase}-{next(_COUNT)}").touch()


def _install(holds: dict[str, float]) -> None:
    if "build" in holds:  # every table build goes through build_to_file
        import brdfdiff.precompute.build_file as build_file

        real_build = build_file.build_table

        def slow_build(recipe):
            _mark("build")
            time.sleep(holds["build"])
            return real_build(recipe)

        build_file.build_table = slow_build
    if "compare" in holds:
        from brdfdiff.http.routers import compare

        real_compute = compare._compute

        def slow_compute(*args, **kwargs):
            _mark("compare")
            time.sleep(holds["compare"])
            return real_compute(*args, **kwargs)

        compare._compute = slow_compute
    if "kernels" in holds:
        import brdfdiff.warmup as warmup

        def held_kernels(log=None, on_step=None, stop=None):
            _mark("kernels")
            time.sleep(holds["kernels"])
            return 0

        warmup.warm_kernels = held_kernels
        import brdfdiff.infra.kernels as kernels

        kernels.is_warm = lambda: True  # no compiling helper process


if __name__ == "__main__":
    spec = os.environ.get("BRDFDIFF_TEST_HOLD", "")
    holds = {k: float(v) for k, v in (item.split("=") for item in spec.split(",") if item)}
    _install(holds)
    from brdfdiff.cli import main

    sys.exit(main(["serve", *sys.argv[1:]]))
