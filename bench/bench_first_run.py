"""The first minute of a new user: wheel, fresh venv, empty cache, first results (issue 30).

Builds brdfdiff's wheel from a clean copy of this checkout (once, timed: it compiles the
kernels; a copy, so that no build/ folder of an earlier build speeds it up), then, for
each round, makes a fresh virtual environment, installs the wheel into it and times, each from
an empty cache directory (``BRDFDIFF_CACHE_DIR``, an empty ``HOME``) and an empty working
directory:

* ``install``: ``pip install WHEEL`` (its dependencies from the package index or pip's cache);
* ``import``: ``import brdfdiff`` and the comparison API (``brdfdiff.api``);
* ``first compare``: ``brdfdiff.compare`` of two GGX BRDFs on the default surface at 640x480,
  from the import on (the default table is built, the kernels loaded);
* ``serve to ok``: ``brdfdiff serve`` until ``GET /v1/health`` answers 200 ``ok``, and the
  ``POST /v1/compare`` right after it;
* ``first check``: ``brdfdiff check`` of one pair (a CI job's first step).

Prints every round and the median of each phase.  Targets (issue 30): first compare <= 10 s,
serve to ok <= 15 s with the compare after it <= 1 s, first check <= 15 s.  ``--source`` also
times ``pip install .`` of the checkout into a fresh venv (the README's first command)::

    python bench/bench_first_run.py --rounds 3 [--source]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REF = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
TEST = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}

FIRST_COMPARE = """
import json, sys, time
t0 = time.perf_counter()
import brdfdiff, brdfdiff.api
t1 = time.perf_counter()
r = brdfdiff.compare(json.loads(sys.argv[1]), json.loads(sys.argv[2]), resolution=(640, 480))
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "compare_s": t2 - t1,
                  "surfaces": list(r.surfaces)}))
"""


def _run(cmd, env=None, cwd=None, timeout=900) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=cwd, check=True, timeout=timeout,
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return time.perf_counter() - t0


def _fresh_env(base: Path) -> dict:
    """An environment with an empty cache and home (nothing of an earlier run is seen)."""
    for d in ("cache", "home", "cwd"):
        shutil.rmtree(base / d, ignore_errors=True)
        (base / d).mkdir(parents=True)
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("BRDFDIFF_", "NUMBA_", "PYTHON"))}
    # pip's own cache stays where it is (a fresh machine downloads instead)
    env.setdefault("PIP_CACHE_DIR", str(Path.home() / ".cache" / "pip"))
    env |= {"BRDFDIFF_CACHE_DIR": str(base / "cache"), "HOME": str(base / "home")}
    return env


def clean_source(dest: Path) -> Path:
    """A copy of the files git tracks or would track (as a fresh clone: no build/ folder of an
    earlier build can speed the build up)."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                            check=True, capture_output=True, text=True).stdout
    for rel in filter(None, listed.split("\0")):
        if (ROOT / rel).is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, dest / rel)
    return dest


def build_wheel(out: Path, src: Path) -> tuple[Path, float]:
    """``pip wheel --no-deps`` of a clean copy; returns the wheel and the seconds."""
    t = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out),
              str(src)])
    (wheel,) = out.glob("brdfdiff-*.whl")
    return wheel, t


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve_to_ok(venv: Path, env: dict, cwd: Path) -> tuple[float, float]:
    port = _free_port()
    t0 = time.perf_counter()
    proc = subprocess.Popen([str(venv / "bin" / "brdfdiff"), "serve", "--port", str(port)],
                            env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"brdfdiff serve exited with {proc.returncode}")
            if time.perf_counter() - t0 > 600:
                raise RuntimeError("brdfdiff serve not ok after 600 s")
            try:
                with urllib.request.urlopen(base + "/v1/health", timeout=5) as r:
                    if json.load(r).get("status") == "ok":
                        break
            except (urllib.error.URLError, ConnectionError, TimeoutError, ValueError):
                pass
            time.sleep(0.1)
        ok = time.perf_counter() - t0
        body = json.dumps({"reference": REF, "test": TEST}).encode()
        req = urllib.request.Request(base + "/v1/compare", data=body, method="POST",
                                     headers={"Content-Type": "application/json"})
        t1 = time.perf_counter()
        with urllib.request.urlopen(req, timeout=120) as r:
            r.read()
        return ok, time.perf_counter() - t1
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def one_round(wheel: Path, work: Path) -> dict:
    """One fresh venv: install, then each phase from an empty cache."""
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    venv = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = str(venv / "bin" / "python")
    env = _fresh_env(work)
    row = {"install_s": _run([py, "-m", "pip", "install", "-q", str(wheel)], env=env)}
    env = _fresh_env(work)
    t0 = time.perf_counter()
    out = subprocess.run([py, "-c", FIRST_COMPARE, json.dumps(REF), json.dumps(TEST)], env=env,
                         cwd=work / "cwd", check=True, capture_output=True, text=True)
    row["process_s"] = time.perf_counter() - t0
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    row |= {"import_s": doc["import_s"], "first_compare_s": doc["compare_s"],
            "default_surfaces": doc["surfaces"]}
    env = _fresh_env(work)
    row["serve_ok_s"], row["compare_after_ok_s"] = _serve_to_ok(venv, env, work / "cwd")
    env = _fresh_env(work)
    row["first_check_s"] = _run([str(venv / "bin" / "brdfdiff"), "check", json.dumps(REF),
                                 json.dumps(TEST), "--fail-above", "delta_e2000=50"],
                                env=env, cwd=work / "cwd")
    return row


def source_install(work: Path, src: Path) -> float:
    """``pip install .`` of a clean copy into a fresh venv (the README's first command)."""
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    venv = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    env = _fresh_env(work)
    return _run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "."], env=env,
                cwd=src)


PHASES = ["install_s", "import_s", "first_compare_s", "process_s", "serve_ok_s",
          "compare_after_ok_s", "first_check_s"]
TARGETS = {"first_compare_s": 10.0, "serve_ok_s": 15.0, "compare_after_ok_s": 1.0,
           "first_check_s": 15.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--wheel", type=Path, help="use this wheel instead of building one")
    ap.add_argument("--source", action="store_true",
                    help="also time `pip install .` into a fresh venv")
    ap.add_argument("--json", type=Path, help="write the rounds and medians here")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="brdfdiff-first-run-") as d:
        d = Path(d)
        doc: dict = {"rounds": []}
        if args.wheel:
            wheel = args.wheel
        else:
            wheel, doc["wheel_build_s"] = build_wheel(d / "wheel",
                                                      clean_source(d / "src-wheel"))
            print(f"wheel built in {doc['wheel_build_s']:.1f} s: {wheel.name} "
                  f"({wheel.stat().st_size / 1e6:.1f} MB)", flush=True)
        doc["wheel_mb"] = round(wheel.stat().st_size / 1e6, 2)
        if args.source:
            doc["pip_install_dot_s"] = source_install(d / "source",
                                                      clean_source(d / "src-install"))
            print(f"pip install . (fresh venv): {doc['pip_install_dot_s']:.1f} s", flush=True)
        for k in range(args.rounds):
            row = one_round(wheel, d / f"round{k}")
            doc["rounds"].append(row)
            print(f"round {k + 1}: " + ", ".join(f"{p} {row[p]:.2f}" for p in PHASES),
                  flush=True)
        med = {p: statistics.median(r[p] for r in doc["rounds"]) for p in PHASES}
        doc["median"] = med
        print(f"\nmedian of {args.rounds} rounds (s), empty cache each phase:")
        for p in PHASES:
            target = TARGETS.get(p)
            verdict = "" if target is None else (
                f"  target <= {target:g}: {'met' if med[p] <= target else 'MISSED'}")
            print(f"  {p:20s} {med[p]:8.2f}{verdict}")
        print(f"  default surface(s): {doc['rounds'][0]['default_surfaces']}")
        if args.json:
            args.json.write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
