"""Single-client HTTP overhead of ``POST /v1/compare`` over the in-process engine.

    python bench/bench_http.py [--repeat 40] [--rounds 3] [--block 10] [--tables DIR]
        [--processes N] [--workers N]

Starts ``brdfdiff serve`` on a free loopback port and waits until it is ready and done with
its background builds, then alternates short blocks (``--block``, each after one untimed call)
of in-process :func:`brdfdiff.engine.compare` calls and of HTTP requests from one client
(httpx, keep-alive) on the same GGX pair (surface2, 640x480, default metrics, blind-spot
report on), so both are measured in the same run on the same machine state.  Two workloads:
``same-pair`` (the reference and the test repeat) and ``vary-test`` (one reference, a new test
roughness per request: a fitting loop).  Prints the medians and their difference (HTTP -
engine), target <= 5 ms.

It also prints the paired overhead: per request, the client's latency minus the engine time the
server itself measured for that request (the ``timings_ms`` of the response, summed over its
parts).  That is the cost of the HTTP layer alone; the difference of the medians also includes
whatever makes the server's engine slower or faster than this process's.
"""

from __future__ import annotations

import argparse
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_load import make_body, start_server  # noqa: E402

TARGET_MS = 5.0


def _engine_call(store, cache, body):
    from brdfdiff.brdf import parse_material
    from brdfdiff.engine import compare

    ref, test = parse_material(body["reference"]), parse_material(body["test"])
    return compare(ref, test, surfaces=body["surfaces"], resolution=body["resolution"],
                   store=store, reference_cache=cache)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=40, help="calls per block")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of --repeat calls per side")
    ap.add_argument("--block", type=int, default=10,
                    help="timed calls per side before switching (default 10), after one "
                    "untimed call: short blocks let the machine's drift hit both sides alike, "
                    "and the untimed call absorbs the switch (the previous side's OpenMP "
                    "threads spin for a few ms after their last kernel)")
    ap.add_argument("--tables", help="table directory (default BRDFDIFF_TABLES or user cache)")
    ap.add_argument("--processes", type=int, default=1, help="server processes")
    ap.add_argument("--workers", type=int, help="server worker threads per process")
    args = ap.parse_args(argv)

    import numba

    from brdfdiff.engine import ReferenceCache, TableStore

    store = TableStore(args.tables)
    cache = ReferenceCache()
    proc, base = start_server(args.tables, args.workers, processes=args.processes)
    out = {}
    try:
        with httpx.Client(base_url=base, timeout=60) as client:
            health = client.get("/v1/health").json()
            for workload in ("same-pair", "vary-test"):
                eng, web, paired = [], [], []
                k = 0
                for _ in range(10):  # warm both paths
                    _engine_call(store, cache, make_body(workload, k))
                    client.post("/v1/compare", json=make_body(workload, k)).raise_for_status()
                    k += 1
                for _ in range(max(1, args.rounds * args.repeat // args.block)):
                    _engine_call(store, cache, make_body(workload, k))  # untimed: the switch
                    for _ in range(args.block):
                        body = make_body(workload, k)
                        k += 1
                        t0 = time.perf_counter()
                        _engine_call(store, cache, body)
                        eng.append(time.perf_counter() - t0)
                    client.post("/v1/compare", json=make_body(workload, k)).raise_for_status()
                    for _ in range(args.block):
                        body = make_body(workload, k)
                        k += 1
                        t0 = time.perf_counter()
                        r = client.post("/v1/compare", json=body)
                        dt = time.perf_counter() - t0
                        web.append(dt)
                        r.raise_for_status()
                        server_ms = sum(r.json()["surfaces"]["surface2"]["timings_ms"].values())
                        paired.append(1e3 * dt - server_ms)
                out[workload] = (1e3 * statistics.median(eng), 1e3 * statistics.median(web),
                                 statistics.median(paired))
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
    print(f"server {base}: {args.processes} process(es), {health['workers']} worker thread(s) "
          f"each; engine in this process with {numba.get_num_threads()} numba thread(s)")
    print(f"GGX pair on surface2 640x480, default metrics, blind spot on; median of "
          f"{args.rounds} x {args.repeat} per side, alternated in blocks of {args.block}")
    worst = 0.0
    for workload, (e, w, pair) in out.items():
        worst = max(worst, w - e)
        print(f"{workload:10s} engine {e:6.1f} ms   HTTP {w:6.1f} ms   difference {w - e:+6.1f} ms"
              f"   paired overhead {pair:5.1f} ms   (target <= {TARGET_MS:g})")
    print("target (difference of the medians, both workloads) "
          + ("met" if worst <= TARGET_MS else "NOT met"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
