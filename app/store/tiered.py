"""Memory in front of disk, with an optional shared tier (Redis, app/store/redis_tier.py)
between them: reads try each in turn (promoting hits into the faster tiers); writes go to
all."""

from __future__ import annotations

from .base import ResultStore, StoredResult, StoreStats
from .disk import DiskStore
from .memory import MemoryStore


class TieredStore(ResultStore):
    name = "tiered"

    def __init__(
        self, memory: MemoryStore, disk: DiskStore, shared: ResultStore | None = None
    ) -> None:
        self.memory = memory
        self.disk = disk
        self.shared = shared

    async def open(self) -> None:
        await self.memory.open()
        if self.shared is not None:
            await self.shared.open()
        await self.disk.open()

    async def get(self, key: str) -> StoredResult | None:
        found = self.memory.get_now(key)
        if found is not None:
            return found
        if self.shared is not None:
            found = await self.shared.get(key)
            if found is not None:
                await self.memory.put(key, found)
                return found
        found = await self.disk.get(key)
        if found is not None:
            await self.memory.put(key, found)
            if self.shared is not None:
                await self.shared.put(key, found)  # let the other replicas have it too
        return found

    def peek(self, key: str) -> StoredResult | None:
        return self.memory.get_now(key)

    async def put(self, key: str, result: StoredResult) -> None:
        await self.memory.put(key, result)
        if self.shared is not None:
            await self.shared.put(key, result)
        await self.disk.put(key, result)

    def stats(self) -> dict[str, StoreStats]:
        shared = self.shared.stats() if self.shared is not None else {}
        return {**self.memory.stats(), **shared, **self.disk.stats()}
