"""brdfdiff.lru.ByteLRU, the one byte-bounded LRU (reference cache, uploaded BRDFs)."""

import threading

import pytest

from brdfdiff.errors import InvalidInput
from brdfdiff.lru import ByteLRU


def test_evicts_least_recently_used_by_bytes():
    lru = ByteLRU(100)
    assert lru.put("a", 1, 40) and lru.put("b", 2, 40)
    assert lru.get("a") == 1  # a is now the most recent
    assert lru.put("c", 3, 40)  # 120 > 100: b (least recent) goes
    assert lru.get("b") is None and lru.get("a") == 1 and lru.get("c") == 3
    assert lru.nbytes == 80 and len(lru) == 2


def test_oversized_entry_is_not_kept_and_held_key_keeps_its_value():
    lru = ByteLRU(10)
    assert not lru.put("big", object(), 11) and len(lru) == 0
    assert lru.put("k", "first", 5) and lru.put("k", "second", 5)
    assert lru.get("k") == "first" and lru.nbytes == 5
    lru.pop("k")
    lru.pop("missing")
    assert lru.nbytes == 0 and lru.get("k") is None
    with pytest.raises(InvalidInput, match="max_bytes"):
        ByteLRU(-1)


def test_byte_count_stays_exact_under_threads():
    lru = ByteLRU(1000)

    def work(t):
        for k in range(2000):
            lru.put((t, k % 50), k, 7)
            lru.get((t, (k * 7) % 50))
            if k % 13 == 0:
                lru.pop((t, k % 50))

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert lru.nbytes == 7 * len(lru) <= 1000
