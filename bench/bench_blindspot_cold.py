"""What the blind-spot report adds to a compare with a cold reference (cache off).

    python bench/bench_blindspot_cold.py [--repeat 15] [--rounds 6] [--base PATH ...]

An anisotropic GGX pair (alpha_x 0.2 / alpha_y 0.35 against 0.25 / 0.3, so the blind spot is
on the 4D domain) is compared on surface2 at 640 x 480 with ``ReferenceCache(0)`` (the
reference is shaded, converted and sampled on the blind-spot domain on every call), once with
``blind_spot=True`` and once with ``blind_spot=False``, the two alternating call by call.
Printed per checkout: the median compare with and without the blind spot, their difference
(the figure of the issue, ms), the median of the per-call differences and the median of the
``blind_spot`` timing part.

Each checkout (this one, and every ``--base PATH``: another checkout of brdfdiff, for instance
``git worktree add /tmp/old bebc366``) runs in its own worker process that imports brdfdiff
from that checkout (the package mapping of its ``pyproject.toml``, ``brdfdiff`` = service/,
``brdfdiff.precompute`` = precompute/, in front of the installed one); the workers take turns,
``--rounds`` rounds of ``--repeat`` pairs each, in an order that alternates, so every figure
comes from the same session.  The medians are over all rounds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

REF = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.35, "f0": 0.9}}
TEST = {"model": "ggx", "params": {"alpha_x": 0.25, "alpha_y": 0.3, "f0": 0.9}}
SURFACE, SIZE = "surface2", (640, 480)
HERE = Path(__file__).resolve().parents[1]


def _import_from(checkout: Path) -> None:
    """Import ``brdfdiff`` (and its mapped subpackages) from ``checkout``, ahead of any
    installed or editable brdfdiff."""
    import importlib.abc
    import importlib.machinery
    import importlib.util

    tool = tomllib.loads((checkout / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapping = {name: checkout / folder for name, folder in tool["package-dir"].items()}

    class Finder(importlib.abc.MetaPathFinder):
        def find_spec(self, fullname, path=None, target=None):
            if fullname in mapping:
                return importlib.util.spec_from_file_location(
                    fullname, mapping[fullname] / "__init__.py",
                    submodule_search_locations=[str(mapping[fullname])])
            parent, _, _ = fullname.rpartition(".")
            if parent in mapping:
                return importlib.machinery.PathFinder.find_spec(fullname,
                                                                [str(mapping[parent])])
            return None

    sys.meta_path.insert(0, Finder())


def _worker(checkout: Path) -> None:
    """Serve ``run K`` lines on stdin: K alternating on/off compares, one JSON line back."""
    _import_from(checkout)
    import brdfdiff
    from brdfdiff.brdf import parse_material
    from brdfdiff.engine import compare
    from brdfdiff.reference_cache import ReferenceCache
    from brdfdiff.table_store import TableStore

    assert Path(brdfdiff.__file__).resolve().is_relative_to(checkout.resolve()), brdfdiff
    try:  # the service's heap tuning (older code did it inside compare)
        from brdfdiff.infra.allocator import tune_allocator

        tune_allocator()
    except ImportError:
        pass
    store = TableStore()
    ref, test = parse_material(REF), parse_material(TEST)
    cache = ReferenceCache(0)

    def run(blind_spot):
        t0 = time.perf_counter()
        r = compare(ref, test, surfaces=[SURFACE], resolution=SIZE, store=store,
                    reference_cache=cache, blind_spot=blind_spot)
        dt = 1e3 * (time.perf_counter() - t0)
        return dt, r.surfaces[SURFACE]

    for blind_spot in (False, True, False, True):  # compile, build or read the table
        _, part = run(blind_spot)
    domain = getattr(part.blind_spot, "domain", "4d")  # older code: the 4D domain only
    print(json.dumps({"ready": str(checkout), "domain": domain}), flush=True)
    for line in sys.stdin:
        k = int(line.split()[1])
        on, off, part_ms = [], [], []
        for i in range(k):
            for blind_spot in ((True, False) if i % 2 == 0 else (False, True)):
                dt, res = run(blind_spot)
                (on if blind_spot else off).append(dt)
                if blind_spot:
                    part_ms.append(res.timings_ms["blind_spot"])
        print(json.dumps({"on": on, "off": off, "part": part_ms}), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15, help="on/off pairs per round")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--base", type=Path, action="append", default=[],
                    help="another brdfdiff checkout to measure in the same session")
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        _worker(args.worker)
        return
    checkouts = [HERE] + [p.resolve() for p in args.base]
    procs = []
    for c in checkouts:
        p = subprocess.Popen([sys.executable, __file__, "--worker", str(c)], text=True,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        procs.append(p)
    domains = []
    for p in procs:  # one at a time: warm-ups do not overlap the timed rounds
        domains.append(json.loads(p.stdout.readline())["domain"])
    data = [{"on": [], "off": [], "part": []} for _ in procs]
    for r in range(args.rounds):
        order = range(len(procs)) if r % 2 == 0 else reversed(range(len(procs)))
        for i in order:
            procs[i].stdin.write(f"run {args.repeat}\n")
            procs[i].stdin.flush()
            got = json.loads(procs[i].stdout.readline())
            for key in data[i]:
                data[i][key] += got[key]
    for p in procs:
        p.stdin.close()
        p.wait()
    print(f"{REF['params']} vs {TEST['params']} on {SURFACE} {SIZE[0]}x{SIZE[1]}, reference "
          f"cache off; medians of {args.rounds} x {args.repeat} alternating on/off pairs")
    for c, d, dom in zip(checkouts, data, domains, strict=True):
        on, off = statistics.median(d["on"]), statistics.median(d["off"])
        paired = statistics.median(a - b for a, b in zip(d["on"], d["off"], strict=True))
        print(f"  {str(c):28s} blind spot on {on:7.1f} ms  off {off:7.1f} ms  "
              f"on - off {on - off:+6.1f} ms  (paired {paired:+6.1f})  "
              f"blind_spot part {statistics.median(d['part']):5.2f} ms  [{dom}]")


if __name__ == "__main__":
    main()
