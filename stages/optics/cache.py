"""A bounded, thread-safe cache of transfer functions.

Propagating many tiles (or many iterations) between the same two planes
repeats the same transfer function; building it costs about as much as the
FFT pair it multiplies, so caching it nearly halves a repeated propagation.
The cache is keyed by everything the transfer function depends on (method,
shapes, pitch, wavelength, distance, offset, dtype, band limit), evicts the
least recently used entries once the cached bytes exceed a bound, and builds
each key once even when many threads (dask's threaded scheduler) ask for it
at the same time.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Callable, Hashable

import numpy as np

#: Default bound: 512 MiB, room for a few 2048x2048 complex128 transfer functions.
DEFAULT_MAX_BYTES = 512 * 2**20


def _nbytes(value) -> int:
    if isinstance(value, np.ndarray):
        return value.nbytes
    if isinstance(value, (tuple, list)):
        return sum(_nbytes(v) for v in value)
    return 0


def _freeze(value):
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
    elif isinstance(value, (tuple, list)):
        for v in value:
            _freeze(v)
    return value


class TransferCache:
    """LRU cache bounded by bytes; safe to share between threads.

    Parameters
    ----------
    max_bytes : int
        Upper bound on the bytes of cached arrays. A value larger than the
        bound is returned but not kept.

    Notes
    -----
    Cached arrays are made read-only, so a caller cannot corrupt an entry by
    multiplying into it. While one thread builds a key, other threads asking
    for the same key wait for it instead of building it again.
    """

    def __init__(self, max_bytes: int = DEFAULT_MAX_BYTES):
        if max_bytes < 0:
            raise ValueError(f"TransferCache max_bytes={max_bytes} must be >= 0")
        self.max_bytes = int(max_bytes)
        self._lock = threading.Lock()
        self._entries: OrderedDict = OrderedDict()
        self._building: dict = {}
        self.bytes = 0
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable, build: Callable[[], object]):
        """Return the cached value for ``key``, calling ``build()`` once if missing."""
        while True:
            with self._lock:
                if key in self._entries:
                    self._entries.move_to_end(key)
                    self.hits += 1
                    return self._entries[key]
                event = self._building.get(key)
                owner = event is None
                if owner:
                    event = self._building[key] = threading.Event()
                    self.misses += 1
            if not owner:
                # Another thread builds this key; once it is done the entry is
                # there, or (its build failed or was too big to keep) we build it.
                event.wait()
                continue
            try:
                value = _freeze(build())
            except BaseException:
                with self._lock:
                    self._building.pop(key, None)
                event.set()
                raise
            size = _nbytes(value)
            with self._lock:
                if size <= self.max_bytes:
                    self._entries[key] = value
                    self.bytes += size
                    while self.bytes > self.max_bytes and self._entries:
                        _, old = self._entries.popitem(last=False)
                        self.bytes -= _nbytes(old)
                self._building.pop(key, None)
            event.set()
            return value

    def clear(self) -> None:
        """Drop every entry and reset the counters."""
        with self._lock:
            self._entries.clear()
            self.bytes = 0
            self.hits = 0
            self.misses = 0

    def __len__(self) -> int:
        with self._lock:
            return len(self._entries)


#: The cache every propagation in this process shares. Set
#: ``TRANSFER_CACHE.max_bytes`` to change its bound, ``clear()`` to empty it.
TRANSFER_CACHE = TransferCache()
