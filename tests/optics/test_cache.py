"""The transfer-function cache: LRU by bytes, one build per key across threads."""

import threading
import time

import numpy as np
import pytest

from stages.optics.cache import TRANSFER_CACHE, TransferCache
from stages.optics.propagate import propagate


def test_lru_eviction_by_bytes():
    cache = TransferCache(max_bytes=3 * 800)
    for key in "abc":
        cache.get(key, lambda: np.zeros(100))  # 800 bytes each
    cache.get("a", lambda: pytest.fail("a must be cached"))
    cache.get("d", lambda: np.zeros(100))  # evicts the least recently used: b
    assert len(cache) == 3 and cache.bytes == 2400
    built = []
    cache.get("b", lambda: built.append(1) or np.zeros(100))
    assert built == [1]
    big = cache.get("huge", lambda: np.zeros(1000))  # larger than the bound: returned, not kept
    assert big.shape == (1000,) and cache.bytes <= cache.max_bytes


def test_entries_are_read_only():
    cache = TransferCache()
    arr = cache.get("k", lambda: np.ones(4))
    with pytest.raises(ValueError):
        arr *= 2


def test_threads_build_once():
    cache = TransferCache()
    calls = []

    def build():
        calls.append(1)
        time.sleep(0.05)
        return np.arange(10.0)

    results = []
    threads = [threading.Thread(target=lambda: results.append(cache.get("k", build))) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1 and len(results) == 8
    assert all(r is results[0] for r in results)


def test_failed_build_is_retried():
    cache = TransferCache()
    with pytest.raises(RuntimeError):
        cache.get("k", lambda: (_ for _ in ()).throw(RuntimeError("boom")))
    assert cache.get("k", lambda: np.zeros(2)).shape == (2,)


def test_propagate_reuses_transfer_and_matches_uncached():
    rng = np.random.default_rng(0)
    u = (rng.standard_normal((32, 32)) + 0j).astype(np.complex64)
    kw = dict(pitch=8e-6, wavelength=633e-9, distance=0.0123, method="asm")
    TRANSFER_CACHE.clear()
    first = propagate(u, **kw)
    misses = TRANSFER_CACHE.misses
    second = propagate(u, **kw)
    assert TRANSFER_CACHE.misses == misses and TRANSFER_CACHE.hits >= 1
    np.testing.assert_array_equal(first, second)
    propagate(u, **{**kw, "distance": 0.0124})
    assert TRANSFER_CACHE.misses == misses + 1


def test_propagate_from_threads_agrees():
    rng = np.random.default_rng(2)
    u = (rng.standard_normal((4, 64, 64)) + 0j).astype(np.complex64)
    kw = dict(pitch=8e-6, wavelength=633e-9, distance=0.0321, method="rs")
    TRANSFER_CACHE.clear()
    results = [None] * 4

    def work(i):
        results[i] = propagate(u[i], **kw)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert TRANSFER_CACHE.misses == 1
    serial = propagate(u, **kw)
    for i in range(4):
        np.testing.assert_array_equal(results[i], serial[i])
