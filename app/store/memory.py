"""In-memory LRU tier, bounded by the bytes it holds (not by entry count: results vary from
a few KB to hundreds of MB)."""

from __future__ import annotations

import threading

from cachetools import LRUCache

from .base import ResultStore, StoredResult, StoreStats


def _nbytes(result: StoredResult) -> int:
    return len(result.data)


class _Results(LRUCache[str, StoredResult]):
    """cachetools' LRU sized in result bytes; counts what it evicts."""

    evictions = 0

    def popitem(self) -> tuple[str, StoredResult]:
        item = super().popitem()
        self.evictions += 1
        return item


class MemoryStore(ResultStore):
    name = "memory"

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self._items = _Results(maxsize=max(1, max_bytes), getsizeof=_nbytes)
        self._stats = StoreStats()
        self._lock = threading.Lock()  # batch code may call from threads

    async def get(self, key: str) -> StoredResult | None:
        return self.get_now(key)

    def peek(self, key: str) -> StoredResult | None:
        return self.get_now(key)

    def get_now(self, key: str) -> StoredResult | None:
        with self._lock:
            item = self._items.get(key)  # a hit is the most recent now
            if item is None:
                self._stats.misses += 1
                return None
            self._stats.hits += 1
            return item

    async def put(self, key: str, result: StoredResult) -> None:
        if len(result.data) > self.max_bytes:
            return  # would evict everything and still not fit
        with self._lock:
            self._items.pop(key, None)  # replaced: not an eviction
            self._items[key] = result  # evicts least recently used ones past max_bytes
            self._stats.evictions = self._items.evictions
            self._stats.bytes = int(self._items.currsize)
            self._stats.entries = len(self._items)

    def stats(self) -> dict[str, StoreStats]:
        with self._lock:
            return {self.name: StoreStats(**vars(self._stats))}
