"""Single-client HTTP overhead of ``POST /v1/compare`` over the in-process engine.

    python bench/bench_http.py [--repeat 40] [--rounds 3] [--block 10] [--tables DIR]
        [--processes N] [--workers N]

Starts ``brdfdiff serve`` on a free loopback port and waits until it is ready and done with
its background builds, then alternates short blocks (``--block``, each after one untimed call)
of in-process :func:`brdfdiff.engine.compare` calls and of HTTP requests from one client on
one keep-alive connection, with two client libraries in turn: the standard library's
``http.client`` (the target is judged on it: it measures the service, not a client library's
own cost) and httpx (about 1 ms more per request here), on the same GGX pair (surface2,
640x480, default metrics, blind-spot report on), so all are measured in the same run on the
same machine state.  Two workloads: ``same-pair`` (the reference and the test repeat) and
``vary-test`` (one reference, a new test roughness per request: a fitting loop).  Prints the
overhead: per round, the median of an HTTP block minus the median of the engine block just
before it, and the median of that over the rounds (target <= 5 ms), which cancels the drift of
a shared machine between rounds; and, beside it, the difference of the overall medians.

It also prints the paired overhead: per request, the client's latency minus the engine time the
server itself measured for that request (the ``timings_ms`` of the response, summed over its
parts).  That is the cost of the HTTP layer alone; the difference of the medians also includes
whatever makes the server's engine slower or faster than this process's.
"""

from __future__ import annotations

import argparse
import json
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


class _StdlibClient:
    """One keep-alive connection with the standard library's :mod:`http.client`."""

    def __init__(self, host: str, port: int):
        import http.client

        self.conn = http.client.HTTPConnection(host, port, timeout=60)

    def post(self, body: dict) -> tuple[float, dict]:
        """``(seconds, document)``: the time from sending the request (the JSON encoding
        included) to the whole response read; its decoding is not timed."""
        t0 = time.perf_counter()
        self.conn.request("POST", "/v1/compare", body=json.dumps(body).encode(),
                          headers={"Content-Type": "application/json"})
        resp = self.conn.getresponse()
        data = resp.read()
        dt = time.perf_counter() - t0
        if resp.status != 200:
            raise SystemExit(f"POST /v1/compare: HTTP {resp.status}: {data[:200]!r}")
        return dt, json.loads(data)

    def close(self) -> None:
        self.conn.close()


def _httpx_post(client, body: dict) -> tuple[float, dict]:
    """``(seconds, document)`` of one POST with httpx (its JSON encoding timed, decoding not)."""
    t0 = time.perf_counter()
    r = client.post("/v1/compare", json=body)
    dt = time.perf_counter() - t0
    r.raise_for_status()
    return dt, r.json()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=40, help="calls per block")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of --repeat calls per side")
    ap.add_argument("--block", type=int, default=6,
                    help="timed calls per side before switching (default 6), after one "
                    "untimed call: short blocks let the machine's drift hit both sides alike, "
                    "and the untimed call absorbs the switch (the previous side's OpenMP "
                    "threads spin for a few ms after their last kernel)")
    ap.add_argument("--tables", help="table directory (default BRDFDIFF_TABLES or user cache)")
    ap.add_argument("--processes", type=int, default=1, help="server processes")
    ap.add_argument("--workers", type=int, help="server worker threads per process")
    args = ap.parse_args(argv)

    import numba

    from brdfdiff.reference_cache import ReferenceCache
    from brdfdiff.table_store import TableStore

    store = TableStore(args.tables)
    cache = ReferenceCache()
    proc, base = start_server(args.tables, args.workers, processes=args.processes)
    host, port = base.removeprefix("http://").split(":")
    out = {}
    try:
        with httpx.Client(base_url=base, timeout=60) as hx:
            stdlib = _StdlibClient(host, int(port))
            clients = {"http.client": stdlib.post, "httpx": lambda body: _httpx_post(hx, body)}
            health = hx.get("/v1/health").json()
            for workload in ("same-pair", "vary-test"):
                eng = []
                web = {name: [] for name in clients}
                paired = {name: [] for name in clients}
                block_diff = {name: [] for name in clients}
                k = 0
                for _ in range(10):  # warm every path
                    _engine_call(store, cache, make_body(workload, k))
                    for post in clients.values():
                        post(make_body(workload, k))
                    k += 1
                for _ in range(max(1, args.rounds * args.repeat // args.block)):
                    _engine_call(store, cache, make_body(workload, k))  # untimed: the switch
                    block = []
                    for _ in range(args.block):
                        body = make_body(workload, k)
                        k += 1
                        t0 = time.perf_counter()
                        _engine_call(store, cache, body)
                        block.append(time.perf_counter() - t0)
                    eng += block
                    for name, post in clients.items():
                        post(make_body(workload, k))  # untimed: the switch
                        times = []
                        for _ in range(args.block):
                            body = make_body(workload, k)
                            k += 1
                            dt, doc = post(body)
                            times.append(dt)
                            server_ms = sum(doc["surfaces"]["surface2"]["timings_ms"].values())
                            paired[name].append(1e3 * dt - server_ms)
                        web[name] += times
                        block_diff[name].append(
                            1e3 * (statistics.median(times) - statistics.median(block)))
                out[workload] = (1e3 * statistics.median(eng),
                                 {n: 1e3 * statistics.median(v) for n, v in web.items()},
                                 {n: statistics.median(v) for n, v in paired.items()},
                                 {n: statistics.median(v) for n, v in block_diff.items()})
            stdlib.close()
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
    for workload, (e, webs, pairs, diffs) in out.items():
        for name in webs:
            w, pair, d = webs[name], pairs[name], diffs[name]
            if name == "http.client":
                worst = max(worst, d)
            print(f"{workload:10s} {name:11s} engine {e:5.1f} ms  HTTP {w:5.1f} ms  "
                  f"overhead {d:+4.1f} ms (difference of medians {w - e:+4.1f})  "
                  f"paired {pair:3.1f} ms")
    print(f"target (overhead with http.client, both workloads, <= {TARGET_MS:g} ms) "
          + ("met" if worst <= TARGET_MS else "NOT met"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
