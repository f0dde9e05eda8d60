"""Memory in front of disk: reads try memory, then disk (promoting hits); writes go to both."""

from __future__ import annotations

from .base import ResultStore, StoredResult, StoreStats
from .disk import DiskStore
from .memory import MemoryStore


class TieredStore(ResultStore):
    name = "tiered"

    def __init__(self, memory: MemoryStore, disk: DiskStore) -> None:
        self.memory = memory
        self.disk = disk

    async def open(self) -> None:
        await self.memory.open()
        await self.disk.open()

    async def get(self, key: str) -> StoredResult | None:
        found = self.memory.get_now(key)
        if found is not None:
            return found
        found = await self.disk.get(key)
        if found is not None:
            await self.memory.put(key, found)
        return found

    def peek(self, key: str) -> StoredResult | None:
        return self.memory.get_now(key)

    async def put(self, key: str, result: StoredResult) -> None:
        await self.memory.put(key, result)
        await self.disk.put(key, result)

    def stats(self) -> dict[str, StoreStats]:
        return {**self.memory.stats(), **self.disk.stats()}
