"""brdfdiff's kernels on a machine without prebuilt ones: compiled once, with progress.

The manifest (:data:`MANIFEST`, ``kernel_manifest.json`` beside this module, recorded by
``python -m brdfdiff.precompute.prebuild record``) lists every kernel and signature.  The
wheel's build compiles it into the package (:mod:`brdfdiff.infra.kernel_cache`); where those
prebuilt kernels do not serve (a source checkout, another CPU or numba), :func:`ensure_kernels`
compiles one group of them on first use, logging on ``brdfdiff.kernels`` and drawing a bar
(:class:`brdfdiff.progress.Progress`), and leaves a marker so that the next process knows.
Kernels are imported by module name from the manifest: this floor imports none of them.
"""

from __future__ import annotations

import importlib
import json
import logging
import threading
from importlib import metadata
from pathlib import Path

from brdfdiff.errors import raise_if_stopped
from brdfdiff.infra.atomic import write_bytes_atomic
from brdfdiff.infra.kernel_cache import cache_root_for_kernels, prebuilt_status
from brdfdiff.progress import Progress

__all__ = ["MANIFEST", "load_manifest", "parse_signature", "TABLE_MODULES", "KERNEL_GROUPS",
           "kernels_ready", "ensure_kernels", "is_warm", "mark_warm"]

_log = logging.getLogger("brdfdiff.kernels")


#: The list of kernels and signatures to prebuild (written by
#: :func:`brdfdiff.precompute.prebuild.record`).
MANIFEST = Path(__file__).with_name("kernel_manifest.json")


def parse_signature(text: str) -> tuple:
    """A numba signature from its ``repr`` (as :func:`~brdfdiff.precompute.prebuild.record`
    writes it).

    Parameters
    ----------
    text : str
        ``repr`` of a tuple of numba types, e.g.
        ``"(Array(float32, 1, 'C', False, aligned=True), int64)"``.

    Returns
    -------
    tuple of numba.core.types.Type
    """
    from numba.core import types

    class _Literal:  # ``Literal[int](3)``, numba's repr of a literal argument
        def __getitem__(self, _kind):
            return types.literal

    # numba's names first (``bool`` is numba's boolean type); Python's only where numba has
    # none (the kind in ``Literal[int]``)
    names = ({"int": int, "str": str, "float": float, "True": True, "False": False}
             | dict(vars(types)) | {"Literal": _Literal()})
    sig = eval(text, {"__builtins__": {}}, names)  # noqa: S307 - our own file
    return sig if isinstance(sig, tuple) else (sig,)


def load_manifest(path: Path = MANIFEST) -> list[dict]:
    """The manifest's entries: ``{"module", "name", "signatures": [str], "seconds"}``."""
    return json.loads(Path(path).read_text())["kernels"]


#: Modules whose kernels only the table builds use (the offline stage's ray caster); every
#: other kernel is on the comparison path.
TABLE_MODULES = ("brdfdiff.precompute.render", "brdfdiff.precompute.tracing",
                 "brdfdiff.precompute.bounds", "brdfdiff.precompute.surfaces")
KERNEL_GROUPS = ("compare", "tables")
_ensured: set[str] = set()
_ensure_lock = threading.Lock()


def _group_of(module: str) -> str:
    return "tables" if module in TABLE_MODULES else "compare"


def kernels_ready(group: str = "compare") -> bool:
    """Whether ``group``'s kernels (``"compare"`` or ``"tables"``) load without compiling:
    the installation's prebuilt kernels serve this process
    (:func:`~brdfdiff.infra.kernel_cache.prebuilt_status`), or this machine's cache
    was filled (:func:`ensure_kernels`, :func:`warm_kernels`)."""
    # warm_kernels (is_warm) compiles the comparison path only, not the table builder
    return (group in _ensured or prebuilt_status()[0]
            or (group == "compare" and is_warm()) or _marker(group).is_file())


def ensure_kernels(group: str = "compare", stop=None) -> int:
    """Make sure ``group``'s kernels are compiled, saying so while they compile.

    With prebuilt kernels for this machine (a wheel built here) this does nothing.  Else,
    once per machine, it compiles (or loads from this machine's cache) every kernel of the
    group listed in :data:`MANIFEST`, one by one, logging the
    phase on ``brdfdiff.kernels`` and drawing a bar where one can be seen
    (:class:`brdfdiff.progress.Progress`), instead of compiling them silently, one at a
    time, inside the first comparison.  Thread-safe: a second caller waits for the first.

    Parameters
    ----------
    group : {"compare", "tables"}
        The comparison path's kernels, or the table builder's.
    stop : threading.Event, optional
        Checked between kernels (raises :class:`BuildStopped`).

    Returns
    -------
    int
        Signatures compiled or loaded (0 when nothing was to do).
    """
    if group not in KERNEL_GROUPS:
        raise ValueError(f"group must be one of {KERNEL_GROUPS}, got {group!r}")
    if group in _ensured:
        return 0
    with _ensure_lock:
        if kernels_ready(group):
            _ensured.add(group)
            return 0
        entries = [e for e in load_manifest() if _group_of(e["module"]) == group]
        n = sum(len(e["signatures"]) for e in entries)
        _log.info("kernels: first use on this machine, %s; compiling the %s kernels once "
                  "(cached in %s)", prebuilt_status()[1], group, _marker(group).parent)
        with Progress(f"compiling {group} kernels", n, "kernel", logger=_log) as bar:
            for e in entries:
                disp = getattr(importlib.import_module(e["module"]), e["name"])
                for text in e["signatures"]:
                    raise_if_stopped(stop, "warm-up stopped")
                    disp.compile(parse_signature(text))
                    bar.step(e["name"])
        mark_warm(group)
        _ensured.add(group)
        return n


def _marker(group: str | None = None) -> Path:
    import numba

    try:
        version = metadata.version("brdfdiff")
    except metadata.PackageNotFoundError:
        version = "source"
    # beside brdfdiff's kernels (brdfdiff.infra.kernel_cache)
    tail = "" if group is None else f"-{group}"
    return (Path(cache_root_for_kernels())
            / f"brdfdiff-{version}-numba-{numba.__version__}{tail}.warm")


def is_warm() -> bool:
    """Whether :func:`warm_kernels` has filled numba's cache for this installation."""
    return _marker().is_file()


def mark_warm(group: str | None = None) -> None:
    """Record that numba's cache holds every kernel (see :func:`is_warm`), or those of one
    group (see :func:`kernels_ready`)."""
    marker = _marker(group)
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(marker, b"")
    except OSError:
        pass  # a read-only cache: only a speed hint is lost
