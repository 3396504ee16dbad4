"""A thread-safe least-recently-used map bounded in bytes.

The one LRU of brdfdiff's in-memory caches: the engine's prepared references
(:class:`brdfdiff.reference_cache.ReferenceCache`) and the service's parsed uploads
(:class:`brdfdiff.http.storage.BrdfStore`).  Each entry carries its size, given by the
caller; the least recently used entries are dropped while the total is over the budget.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable

from brdfdiff.errors import InvalidInput

__all__ = ["ByteLRU"]


class ByteLRU:
    """Values by key, at most ``max_bytes`` of them (by their stated sizes), least recently
    used dropped first.

    Parameters
    ----------
    max_bytes : int
        Budget (bytes, >= 0).  An entry larger than the whole budget is not kept.

    Notes
    -----
    Every method takes the map's own lock; a value is never copied.
    """

    def __init__(self, max_bytes: int):
        if max_bytes < 0:
            raise InvalidInput(f"max_bytes must be >= 0, got {max_bytes}")
        self.max_bytes = int(max_bytes)
        self._items: OrderedDict[Hashable, tuple[object, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    def get(self, key: Hashable):
        """The value under ``key`` (now the most recently used), or None."""
        with self._lock:
            item = self._items.get(key)
            if item is None:
                return None
            self._items.move_to_end(key)
            return item[0]

    def put(self, key: Hashable, value, size: int) -> bool:
        """Keep ``value`` (``size`` bytes) under ``key`` unless it is over the budget; a key
        already held keeps its value and becomes the most recently used.  Returns whether
        ``key`` is held afterwards."""
        size = int(size)
        if size > self.max_bytes:
            return False
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return True
            self._items[key] = (value, size)
            self._bytes += size
            while self._bytes > self.max_bytes:
                _, (_, old) = self._items.popitem(last=False)
                self._bytes -= old
            return True

    def pop(self, key: Hashable) -> None:
        """Drop ``key`` if held."""
        with self._lock:
            item = self._items.pop(key, None)
            if item is not None:
                self._bytes -= item[1]

    def clear(self) -> None:
        """Drop every entry."""
        with self._lock:
            self._items.clear()
            self._bytes = 0

    @property
    def nbytes(self) -> int:
        """Bytes held (the sum of the stated sizes)."""
        with self._lock:
            return self._bytes

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)
