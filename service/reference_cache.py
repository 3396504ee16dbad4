"""A bounded, thread-safe cache of prepared references (the engine's reference side).

Pipelines that gate compression or fitting compare one reference with many candidates
(``brdfdiff check`` pairs, a service receiving successive fits of one material).  The
reference side of such a comparison, its render and its display, luma and CIELAB images
(:class:`brdfdiff.metrics.PreparedReference`), depends only on the reference BRDF, the direction
table and the display settings, so it is computed once and reused.  Nothing about the test BRDF
or any result is cached: every comparison shades its test BRDF and computes its metrics.

Keys are built by the engine from :meth:`brdfdiff.brdf.BRDF.cache_key` (None = not cacheable),
the table's content digest and view index, the display settings and the light intensity.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable

from .lru import ByteLRU

__all__ = ["ReferenceCache", "DEFAULT_REFERENCE_CACHE_BYTES"]

#: Default memory budget of the engine's reference cache (bytes): about 20 references at
#: 640x480 (linear, display, luma and CIELAB images: about 12.5 MB each).
DEFAULT_REFERENCE_CACHE_BYTES = 256 * 2**20


class ReferenceCache:
    """Least-recently-used cache of objects with an ``nbytes()`` method, bounded in bytes.

    Parameters
    ----------
    max_bytes : int
        Memory budget; 0 disables the cache (every lookup computes).

    Notes
    -----
    Values are computed outside the lock, so two threads missing the same key at once both
    compute it (the values are equal; one is kept).  An entry larger than the whole budget is
    returned but not kept.
    """

    def __init__(self, max_bytes: int = DEFAULT_REFERENCE_CACHE_BYTES):
        self._lru = ByteLRU(max_bytes)  # brdfdiff.lru: raises on a negative budget
        self.max_bytes = self._lru.max_bytes
        self._lock = threading.Lock()  # the counters
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable | None, factory: Callable[[], object]):
        """The value cached under ``key``, or ``factory()`` (kept under ``key``).

        A None key bypasses the cache.
        """
        if key is None or self.max_bytes == 0:
            return factory()
        value = self._lru.get(key)
        with self._lock:
            if value is not None:
                self.hits += 1
                return value
            self.misses += 1
        value = factory()
        self._lru.put(key, value, value.nbytes())
        return value

    def clear(self) -> None:
        """Drop every entry."""
        self._lru.clear()

    @property
    def nbytes(self) -> int:
        """Bytes currently held."""
        return self._lru.nbytes

    def __len__(self) -> int:
        return len(self._lru)
