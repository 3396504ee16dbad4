"""Load test of the HTTP service over loopback against a real ``brdfdiff serve``.

16 concurrent clients post an analytic GGX pair on surface2 at 640x480 with the default
metrics for 30 s; prints throughput, p50 / p99 latency and the error count.  Targets:
>= 20 req/s, p99 <= 500 ms, zero errors.

Usage::

    python bench/bench_load.py [--clients 16] [--duration 30] [--tables DIR] [--url URL]
                               [--workload same-pair|vary-test|unique] [--reference-cache-mb N]
                               [--processes N [N ...]] [--workers N]

``--processes 1 2`` runs the load once per process count (``brdfdiff serve --processes N``)
and prints a line per run, then the throughput of each against the first.

Without ``--url`` a server is started (``brdfdiff serve --port <free>``) and stopped at the end;
its tables come from ``--tables`` (default ``BRDFDIFF_TABLES`` or ``tables/``, missing ones are
built first).  The clients run in this process (one asyncio loop), so on a small machine they
share the CPU with the server.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import httpx
import numpy as np

BODY = {
    "reference": {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2, "f0": 0.04}},
    "test": {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.25, "f0": 0.05}},
    "surfaces": ["surface2"],
    "resolution": [640, 480],
}


WORKLOADS = ("same-pair", "vary-test", "unique")


def make_body(workload: str, k: int) -> dict:
    """Request ``k`` of a workload.

    ``same-pair``: BODY every time (the issue's load test); ``vary-test``: one reference, a
    different test roughness per request (a compression or fitting gate); ``unique``: reference
    and test both differ per request, so nothing on the reference side can be reused.
    """
    if workload == "same-pair":
        return BODY
    step = (k % 997) / 997.0  # 997 distinct roughness values, cycling
    body = {**BODY, "test": {"model": "ggx", "params": {
        "alpha_x": 0.25 + 0.2 * step, "alpha_y": 0.25, "f0": 0.05}}}
    if workload == "unique":
        body["reference"] = {"model": "ggx", "params": {
            "alpha_x": 0.15 + 0.1 * step, "alpha_y": 0.2, "f0": 0.04}}
    return body


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(tables: str | None, workers: int | None, reference_cache_mb: int | None = None,
                 processes: int = 1, extra_env: dict | None = None):
    """Start ``brdfdiff serve`` on a free loopback port; return (process, base URL).

    ``processes`` > 1 adds ``--processes N``; ``extra_env`` adds environment variables.
    """
    port = _free_port()
    exe = shutil.which("brdfdiff")
    cmd = [exe] if exe else [sys.executable, "-m", "brdfdiff.cli"]
    cmd += ["serve", "--host", "127.0.0.1", "--port", str(port)]
    if tables:
        cmd += ["--tables", tables]
    if workers:
        cmd += ["--workers", str(workers)]
    if processes > 1:
        cmd += ["--processes", str(processes)]
    env = dict(os.environ)
    env.update(extra_env or {})
    env.pop("BRDFDIFF_DEFAULT_RESOLUTION", None)
    env.pop("BRDFDIFF_TOKEN", None)
    if reference_cache_mb is not None:
        env["BRDFDIFF_REFERENCE_CACHE_MB"] = str(reference_cache_mb)
    proc = subprocess.Popen(cmd, env=env)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"server exited with {proc.returncode}")
        try:
            r = httpx.get(base + "/v1/health", timeout=1)
            # ready, and done with the background builds (the other recipes and the stacks),
            # which would otherwise compete with the measured requests for the cores
            if r.status_code == 200 and r.json().get("warmup", {}).get("background") != "building":
                return proc, base
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.kill()
    raise SystemExit("server did not become ready")


async def run_load(base: str, clients: int, duration: float, headers: dict,
                   workload: str = "same-pair"):
    """``clients`` loops posting requests of ``workload`` until ``duration`` s; returns
    (latencies, errors, wall)."""
    latencies: list[float] = []
    errors: dict[str, int] = {}
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=base, timeout=60, limits=limits,
                                 headers=headers) as client:
        ok, deadline = 0, time.monotonic() + 300
        while ok < 6:  # warm-up: JIT, table cache; every process ready (503 while starting)
            r = await client.post("/v1/compare", json=BODY)
            if r.status_code == 503 and time.monotonic() < deadline:
                ok = 0
                await asyncio.sleep(0.5)
                continue
            r.raise_for_status()
            ok += 1
        t_end = time.perf_counter() + duration
        counter = iter(range(10**9))

        async def worker():
            while time.perf_counter() < t_end:
                body = make_body(workload, next(counter))
                t0 = time.perf_counter()
                try:
                    r = await client.post("/v1/compare", json=body)
                    ok = r.status_code == 200
                    key = str(r.status_code)
                except httpx.HTTPError as exc:
                    ok, key = False, type(exc).__name__
                if ok:
                    latencies.append(time.perf_counter() - t0)
                else:
                    errors[key] = errors.get(key, 0) + 1

        t0 = time.perf_counter()
        await asyncio.gather(*(worker() for _ in range(clients)))
        wall = time.perf_counter() - t0
    return latencies, errors, wall


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (Linux ``/proc``; NaN elsewhere)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=16)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--tables", help="table directory for the started server")
    ap.add_argument("--workers", type=int,
                    help="server worker threads per process (default: cores / processes)")
    ap.add_argument("--processes", type=int, nargs="+", default=[1],
                    help="server process counts to run in turn (default 1)")
    ap.add_argument("--url", help="use a running server instead of starting one")
    ap.add_argument("--reference-cache-mb", type=int,
                    help="BRDFDIFF_REFERENCE_CACHE_MB of the started server (0 = off)")
    ap.add_argument("--workload", choices=WORKLOADS, default="same-pair",
                    help="same-pair: one GGX pair (the issue's test); vary-test: one reference, "
                    "a new test per request; unique: new reference and test per request")
    args = ap.parse_args(argv)
    headers = {"Authorization": f"Bearer {os.environ['BRDFDIFF_TOKEN']}"} if (
        args.url and os.environ.get("BRDFDIFF_TOKEN")) else {}
    summary = []
    for processes in ([1] if args.url else args.processes):
        summary.append((processes, _one_run(args, headers, processes)))
    if len(summary) > 1:
        first = summary[0][1]
        print("throughput by process count: " + ", ".join(
            f"{p} process(es) {rps:.2f} req/s ({rps / first:.2f}x)" for p, rps in summary))
    return 0


def _one_run(args, headers, processes: int) -> float:
    proc = None
    if args.url:
        base = args.url.rstrip("/")
    else:
        proc, base = start_server(args.tables, args.workers, args.reference_cache_mb,
                                  processes=processes)
    try:
        health = httpx.get(base + "/v1/health", timeout=10).json()
        cpu0 = _cpu_seconds(proc.pid) if proc is not None else float("nan")
        own0 = time.process_time()
        lat, errors, wall = asyncio.run(run_load(base, args.clients, args.duration, headers,
                                                    args.workload))
        server_cpu = (_cpu_seconds(proc.pid) if proc is not None else float("nan")) - cpu0
        client_cpu = time.process_time() - own0
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
    n_err = sum(errors.values())
    lat_ms = np.array(lat) * 1e3
    rps = len(lat) / wall
    p50 = float(np.percentile(lat_ms, 50)) if lat else float("nan")
    p99 = float(np.percentile(lat_ms, 99)) if lat else float("nan")
    cache = ("" if args.reference_cache_mb is None
             else f", reference cache {args.reference_cache_mb} MiB")
    print(f"server {base}: {processes} process(es) x {health['workers']} worker thread(s), "
          f"{os.cpu_count()} CPU(s) visible (clients share them){cache}")
    print(f"{args.clients} clients x {wall:.1f} s, GGX pairs on surface2 640x480, default "
          f"metrics, workload {args.workload}")
    print(f"requests ok   {len(lat)}")
    print(f"throughput    {rps:.2f} req/s   (target >= 20)")
    print(f"latency p50   {p50:.0f} ms")
    print(f"latency p99   {p99:.0f} ms   (target <= 500)")
    n_req = max(1, len(lat) + n_err)
    extra = "" if processes == 1 else " (parent only: the workers are its children)"
    print(f"CPU/request   server {1e3 * server_cpu / n_req:.1f} ms{extra}, "
          f"load clients {1e3 * client_cpu / n_req:.1f} ms")
    print(f"errors        {n_err}   {errors if errors else ''}(target 0)")
    met = rps >= 20 and p99 <= 500 and n_err == 0
    print("targets       " + ("met" if met else "NOT met"))
    return rps

if __name__ == "__main__":
    sys.exit(main())
