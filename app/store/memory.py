"""In-memory LRU tier, bounded by the bytes it holds (not by entry count: results vary from
a few KB to hundreds of MB)."""

from __future__ import annotations

import threading
from collections import OrderedDict

from .base import ResultStore, StoredResult, StoreStats


class MemoryStore(ResultStore):
    name = "memory"

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self._items: OrderedDict[str, StoredResult] = OrderedDict()
        self._stats = StoreStats()
        self._lock = threading.Lock()  # batch code may call from threads

    async def get(self, key: str) -> StoredResult | None:
        return self.get_now(key)

    def peek(self, key: str) -> StoredResult | None:
        return self.get_now(key)

    def get_now(self, key: str) -> StoredResult | None:
        with self._lock:
            item = self._items.get(key)
            if item is None:
                self._stats.misses += 1
                return None
            self._items.move_to_end(key)
            self._stats.hits += 1
            return item

    async def put(self, key: str, result: StoredResult) -> None:
        size = len(result.data)
        if size > self.max_bytes:
            return  # would evict everything and still not fit
        with self._lock:
            old = self._items.pop(key, None)
            if old is not None:
                self._stats.bytes -= len(old.data)
            self._items[key] = result
            self._stats.bytes += size
            while self._stats.bytes > self.max_bytes:
                _, evicted = self._items.popitem(last=False)
                self._stats.bytes -= len(evicted.data)
                self._stats.evictions += 1
            self._stats.entries = len(self._items)

    def stats(self) -> dict[str, StoreStats]:
        with self._lock:
            return {self.name: StoreStats(**vars(self._stats))}
