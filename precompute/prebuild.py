"""Prebuilt kernels: compile every kernel of brdfdiff into the package when its wheel is built.

A fresh installation used to compile about a hundred numba kernels on first use (about
100 s of one core here), so a CI runner, a container or a new notebook kernel waited a
minute or more for its first result.  Like scikit-image or flip-evaluator, which ship
compiled code, brdfdiff now compiles when the wheel is built: ``setup.py`` runs
:func:`build` on the copy of the package in the build folder, and the wheel carries
``brdfdiff/_kernels/`` (about 10 MB of numba cache entries, see
:mod:`brdfdiff.infra.kernel_cache` for how they are found and when they are not used).

What to compile is listed in ``kernel_manifest.json`` beside this file: every dispatcher of
brdfdiff with the signatures it is called with.  It is recorded (:func:`record`) by running
the warm-up (every model, measured format, metric and map), a build of every shipped table
and stack at a small size, and the user-BRDF paths, then reading each dispatcher's
``signatures``; ``tests/precompute/test_prebuild.py`` checks that it is complete.  Rerun it
after changing a kernel's signature::

    python -m brdfdiff.precompute.prebuild record

The build itself (:func:`build`) splits the manifest over ``jobs`` processes (numba compiles
on one core), then checks every entry in one last process, which compiles whatever a race
between the first ones lost, and writes ``BUILD.json``: what the kernels were built for.
Set ``BRDFDIFF_PREBUILD_KERNELS=0`` to build a wheel without them.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from brdfdiff.infra import kernels as first_use
from brdfdiff.infra.atomic import write_bytes_atomic
from brdfdiff.infra.executors import default_workers
from brdfdiff.infra.kernel_cache import build_into, target_description
from brdfdiff.infra.kernels import MANIFEST, load_manifest, parse_signature

__all__ = ["record", "build", "main"]


def _dispatchers():
    """Every numba dispatcher defined in a loaded brdfdiff module: ``(module, name, d)``."""
    from numba.core.dispatcher import Dispatcher

    for modname, mod in sorted(sys.modules.items()):
        if not modname.startswith("brdfdiff") or mod is None:
            continue
        for name, obj in sorted(vars(mod).items()):
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == modname:
                yield modname, name, obj


def _record_workload(log) -> None:
    """Run every path that compiles kernels: the warm-up, every table, the user BRDFs."""
    import numpy as np

    import brdfdiff  # deferred: kernels load after build_into()
    from brdfdiff.table_store import TableStore  # deferred: kernels load after build_into()
    from brdfdiff.warmup import warm_kernels  # deferred: kernels load after build_into()

    log("record: the warm-up (every model, format, metric and map)")
    warm_kernels()
    with tempfile.TemporaryDirectory(prefix="brdfdiff-record-") as d:
        store = TableStore(d)
        for name in store.names():
            log(f"record: table {name}")
            store.get(name, (64, 48))

        def user64(theta_i, phi_i, theta_o, phi_o):
            return np.tile([0.2, 0.3, 0.4], (len(theta_i), 1)) / np.pi

        def user32(theta_i, phi_i, theta_o, phi_o):
            return (np.tile([0.2, 0.3, 0.4], (len(theta_i), 1)) / np.pi).astype(np.float32)

        ggx = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.3}}
        for name in ("surface2", "waves-iso"):
            log(f"record: compares on {name}")
            for test in (user64, user32, {"model": "ggx", "params": {"alpha_x": 0.3}}):
                brdfdiff.compare(ggx, test, surfaces=[name], resolution=(64, 48), tables=d)
            brdfdiff.render(ggx, surface=name, resolution=(64, 48), tables=d)


def record(out: Path = MANIFEST, log=print) -> int:
    """Run brdfdiff's kernel paths and write the manifest of dispatchers and signatures.

    Parameters
    ----------
    out : Path
        The manifest to write (default :data:`MANIFEST`).
    log : callable
        Receives progress lines.

    Returns
    -------
    int
        Number of (dispatcher, signature) entries written.
    """
    from numba.core import event

    seconds: dict[int, float] = {}
    started: dict[tuple, float] = {}
    depth = [0]

    class _Timer(event.Listener):  # our own process: the dev tool times numba's compiles
        def on_start(self, ev):
            started[id(ev.data["dispatcher"]), str(ev.data["args"])] = time.perf_counter()
            depth[0] += 1

        def on_end(self, ev):
            depth[0] -= 1
            t0 = started.pop((id(ev.data["dispatcher"]), str(ev.data["args"])))
            if depth[0] == 0:
                d = id(ev.data["dispatcher"])
                seconds[d] = seconds.get(d, 0.0) + time.perf_counter() - t0

    # what the workload itself calls is recorded, not what an older manifest lists
    first_use._ensured.update(first_use.KERNEL_GROUPS)
    with event.install_listener("numba:compile", _Timer()):
        _record_workload(log)
    from numba.core.dispatcher import Dispatcher

    kernels = []
    for modname, name, disp in _dispatchers():
        sigs = [repr(tuple(s)) for s in disp.signatures]
        for s, text in zip(disp.signatures, sigs, strict=True):
            try:
                back = parse_signature(text)
            except Exception as exc:  # noqa: BLE001 - said with the signature
                raise ValueError(f"{modname}.{name}: signature {text} does not parse "
                                 f"back ({exc})") from None
            if back != tuple(s):
                raise ValueError(f"{modname}.{name}: signature {text} parses back as "
                                 f"{back!r}")
        if sigs:
            kernels.append({"module": modname, "name": name, "signatures": sigs,
                            "seconds": round(seconds.get(id(disp), 0.0), 3)})
    assert all(isinstance(getattr(importlib.import_module(k["module"]), k["name"]), Dispatcher)
               for k in kernels)
    doc = {"about": "brdfdiff's kernels and their signatures, prebuilt into the wheel "
                    "(python -m brdfdiff.precompute.prebuild record writes this file)",
           "kernels": kernels}
    Path(out).write_text(json.dumps(doc, indent=1) + "\n")
    n = sum(len(k["signatures"]) for k in kernels)
    log(f"record: {len(kernels)} kernels, {n} signatures written to {out}")
    return n


def _compile_entries(target: Path, entries: list[dict], label: str) -> int:
    """Compile (or load) ``entries`` into the prebuilt layout at ``target``, in this
    process (which must not have imported a kernel module yet).  Prints one line per
    kernel to stderr.  Returns how many signatures were compiled (not found in ``target``)."""
    build_into(target)
    n_sigs = sum(len(e["signatures"]) for e in entries)
    done = compiled = 0
    t0 = time.perf_counter()
    for e in entries:
        disp = getattr(importlib.import_module(e["module"]), e["name"])
        for text in e["signatures"]:
            sig = parse_signature(text)
            misses = sum(disp.stats.cache_misses.values())
            disp.compile(sig)
            compiled += sum(disp.stats.cache_misses.values()) > misses
            done += 1
        print(f"brdfdiff prebuild {label}: {done}/{n_sigs} {e['module']}.{e['name']} "
              f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    return compiled


def _partition(entries: list[dict], jobs: int) -> list[list[dict]]:
    """Split entries into ``jobs`` lists of about equal recorded compile time (greedy)."""
    bins: list[list[dict]] = [[] for _ in range(max(1, jobs))]
    load = [0.0] * len(bins)
    for e in sorted(entries, key=lambda e: -e.get("seconds", 0.0)):
        i = load.index(min(load))
        bins[i].append(e)
        load[i] += e.get("seconds", 0.0) + 0.05
    return [b for b in bins if b]


def build(target: str | os.PathLike, jobs: int | None = None, manifest: Path = MANIFEST,
          env: dict | None = None) -> dict:
    """Compile every kernel of the manifest into ``target`` (``brdfdiff/_kernels`` of a
    build folder) and write its ``BUILD.json``.

    Runs ``jobs`` processes of ``python -m brdfdiff.precompute.prebuild compile`` (default:
    the number of CPUs this process may use, at most 4), then one that checks every entry.
    ``env`` is their environment (default: this process's), which must import the same
    ``brdfdiff`` whose kernels are built (``setup.py`` puts the build folder first on
    ``PYTHONPATH``).

    Returns
    -------
    dict
        What ``BUILD.json`` holds: the target (numba, Python, triple, CPU, features), the
        number of kernels and signatures, and the seconds it took.
    """
    target = Path(target)
    target.mkdir(parents=True, exist_ok=True)
    entries = load_manifest(manifest)
    if jobs is None:
        jobs = min(4, default_workers())
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="brdfdiff-prebuild-") as d:
        procs = []
        for i, part in enumerate(_partition(entries, jobs)):
            p = Path(d) / f"part{i}.json"
            p.write_text(json.dumps(part))
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "brdfdiff.precompute.prebuild", "compile", str(target),
                 str(p), f"{i + 1}/{jobs}"], env=env, stdin=subprocess.DEVNULL))
        codes = [p.wait() for p in procs]
        if any(codes):
            raise RuntimeError(f"prebuilding kernels failed (exit codes {codes})")
        allp = Path(d) / "all.json"
        allp.write_text(json.dumps(entries))
        out = subprocess.run([sys.executable, "-m", "brdfdiff.precompute.prebuild", "compile",
                              str(target), str(allp), "check", "--info"],
                             env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                             text=True, check=True)
    info = json.loads(out.stdout)
    info |= {"kernels": len(entries), "signatures": sum(len(e["signatures"]) for e in entries),
             "seconds": round(time.perf_counter() - t0, 1)}

    write_bytes_atomic(target / "BUILD.json", (json.dumps(info, indent=1) + "\n").encode())
    return info


def main(argv: list[str] | None = None) -> int:
    """``python -m brdfdiff.precompute.prebuild record [MANIFEST]`` (developers),
    ``... build TARGET [JOBS]`` (``setup.py``), ``... compile TARGET PART LABEL [--info]``
    (the build's workers)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("record", "build", "compile"):
        print(main.__doc__, file=sys.stderr)
        return 2
    cmd, args = argv[0], argv[1:]
    if cmd == "record":
        record(Path(args[0]) if args else MANIFEST,
               log=lambda m: print(m, file=sys.stderr, flush=True))
    elif cmd == "build":
        info = build(args[0], int(args[1]) if len(args) > 1 else None)
        print(json.dumps(info))
    else:
        target, part, label = Path(args[0]), Path(args[1]), args[2]
        compiled = _compile_entries(target, json.loads(part.read_text()), label)
        if "--info" in args:
            print(json.dumps(target_description() | {"compiled_in_check": compiled}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
