"""Keep large NumPy buffers in the C heap instead of returning them to the kernel each time.

A comparison at 640x480 allocates and frees a few dozen image-sized arrays (1-10 MB each).
glibc serves such blocks with ``mmap`` and gives them back with ``munmap`` (its threshold only
adapts up to the last freed block's size, and its heap top is trimmed past twice that), so every
compare touches fresh pages: about 2,600 minor page faults, 4-5 ms of a 20-25 ms compare on
this project's 2-core machine (measured with ``python bench/bench_compare.py``).

:func:`tune_allocator` sets two fixed thresholds with ``mallopt`` (glibc, ``man 3 mallopt``):

* ``M_MMAP_THRESHOLD`` = 32 MiB (glibc's upper limit on 64-bit): blocks below it come from the
  heap, so a freed image buffer is reused by the next compare;
* ``M_TRIM_THRESHOLD`` = 64 MiB: free memory at the top of a heap is given back only beyond
  that, so a process keeps at most about 64 MiB per malloc arena above its working set.

Setting them also turns off glibc's dynamic adjustment.  A no-op on other C libraries (musl,
macOS, Windows), and when ``BRDFDIFF_MALLOC_TUNE=0``.  The ``brdfdiff`` command (and so the
HTTP service it starts) calls it at start; the library does not touch the heap of a program
that imports it, which may opt in by calling :func:`tune_allocator` itself (worth it for a
loop of compares at 640x480).  Results do not depend on it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import threading

__all__ = ["tune_allocator", "is_tuned", "MMAP_THRESHOLD", "TRIM_THRESHOLD"]

#: Bytes: allocations below this come from the heap (glibc's maximum on 64-bit).
MMAP_THRESHOLD = 32 * 1024 * 1024
#: Bytes of free heap top kept before memory is given back to the kernel.
TRIM_THRESHOLD = 64 * 1024 * 1024

# mallopt parameter numbers from glibc's <malloc.h>
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3

_lock = threading.Lock()
_state: dict = {}


def tune_allocator() -> bool:
    """Set glibc's mmap and trim thresholds once per process (see the module docstring).

    Returns
    -------
    bool
        True when both thresholds are set (now or by an earlier call), False when the C
        library has no ``mallopt``, refused, or ``BRDFDIFF_MALLOC_TUNE=0``.
    """
    if "done" in _state:
        return _state["done"]
    with _lock:
        if "done" not in _state:
            _state["done"] = _apply()
    return _state["done"]


def is_tuned() -> bool:
    """Whether :func:`tune_allocator` has set the thresholds in this process."""
    return bool(_state.get("done"))


def _apply() -> bool:
    if os.environ.get("BRDFDIFF_MALLOC_TUNE", "1").strip() == "0":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    # mallopt returns 1 on success and 0 on error
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
