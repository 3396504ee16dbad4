"""Run the live-server tests N times while busy loops load every core; print the tally.

    python bench/stress_live.py [--runs 20] [--load 2] [TEST ...]

Default tests: ``tests/service/http/test_live.py`` and ``tests/service/http/test_shutdown.py``
(real ``brdfdiff serve`` processes, stopped by signals in every phase).  Each run is a fresh
pytest process; the busy loops (one per core by default) run for the whole experiment, so
every run sees a machine at least that loaded.  Prints one line per run and ``K/N passed``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ["tests/service/http/test_live.py", "tests/service/http/test_shutdown.py"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--load", type=int, default=os.cpu_count() or 2,
                    help="busy-loop processes (default: one per core)")
    ap.add_argument("tests", nargs="*", default=DEFAULT)
    args = ap.parse_args()
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(args.load)]
    passed = 0
    try:
        for k in range(args.runs):
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                *args.tests], cwd=ROOT, capture_output=True, text=True)
            tail = (r.stdout.strip().splitlines() or ["(no output)"])[-1]
            passed += r.returncode == 0
            print(f"run {k + 1:2d}: rc {r.returncode} in {time.perf_counter() - t0:6.1f} s  "
                  f"{tail}", flush=True)
            if r.returncode != 0:
                log = ROOT / f"stress-run-{k + 1}.log"
                log.write_text(r.stdout + r.stderr)
                print(f"         output -> {log}", flush=True)
    finally:
        for h in hogs:
            h.kill()
    print(f"{passed}/{args.runs} passed with {args.load} busy loop(s)")
    return 0 if passed == args.runs else 1


if __name__ == "__main__":
    sys.exit(main())
