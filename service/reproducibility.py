"""What a comparison's reproducibility record says about the machine and the software.

The metric kernels are compiled by numba with ``fastmath`` for the CPU they run on, so the
last bits of a metric can depend on the numba and llvmlite versions and on the instruction set
numba targeted, not only on brdfdiff's own version.  :func:`environment` gathers those facts
once per process (the CPU query costs a few milliseconds) for
``CompareResult.reproducibility["environment"]``.  Pure queries: nothing is set.
"""

from __future__ import annotations

import functools
import platform

__all__ = ["environment", "LAST_BITS"]

#: The fields of :func:`environment` whose change can change the last bits of a metric: the
#: compilers and the instruction set of the fastmath kernels, and numpy (the reference
#: implementations and the array arithmetic).  The others (h5py, OpenEXR, the CPU model) are
#: recorded to reproduce the files and to tell machines apart.
LAST_BITS = ("numpy", "numba", "llvmlite", "numba_target_cpu", "numba_isa")

#: Instruction-set levels, highest first, as LLVM names their features.
_ISA_LEVELS = ("avx512f", "avx2", "avx", "sse4.2", "sse4.1", "sse2", "neon", "sve", "asimd")


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return str(getattr(mod, "__version__", None) or "unknown")


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.lower().startswith(("model name", "hardware", "cpu model")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def environment() -> dict:
    """The software and the machine behind a result (computed once per process).

    Returns
    -------
    dict
        ``python``, ``numpy``, ``numba``, ``llvmlite``, ``h5py``, ``OpenEXR`` (versions),
        ``machine`` (e.g. ``x86_64``), ``cpu_model``, ``numba_target_cpu`` (the LLVM CPU name
        numba compiles for: ``NUMBA_CPU_NAME`` when set, else the host's), ``numba_isa`` (the
        highest instruction-set level among the features numba enables:
        ``NUMBA_CPU_FEATURES`` when set, else the host's, as numba itself chooses) and
        ``last_bits`` (:data:`LAST_BITS`: which of these fields can change a metric's last
        bits).  A copy: the caller may keep or change it.
    """
    record = dict(_environment())
    record["last_bits"] = list(record["last_bits"])
    return record


@functools.lru_cache(maxsize=1)
def _environment() -> dict:
    import numba
    import numpy as np

    record = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "llvmlite": _version("llvmlite"),
        "h5py": _version("h5py"),
        "OpenEXR": _version("OpenEXR"),
        "machine": platform.machine(),
        "cpu_model": _cpu_model(),
    }
    target, features = numba.config.CPU_NAME, numba.config.CPU_FEATURES
    try:
        import llvmlite.binding as llvm

        target = target or llvm.get_host_cpu_name()
        features = features or llvm.get_host_cpu_features().flatten()
    except Exception:  # noqa: BLE001 - an llvmlite without the host queries: say so
        target = target or "unknown"
    enabled = {f[1:] for f in (features or "").split(",") if f.startswith("+")}
    record["numba_target_cpu"] = str(target)
    record["numba_isa"] = next((level for level in _ISA_LEVELS if level in enabled), "unknown")
    record["last_bits"] = list(LAST_BITS)
    return record
