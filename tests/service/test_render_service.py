"""RenderService: an interactive caller that joins a batch item's flight is not left waiting
at batch priority."""

from __future__ import annotations

import asyncio

from app.render_service import RenderService
from app.store import MemoryStore, StoredResult
from app.workers import ExecutorStatus, Priority, RenderOutput
from renderer.request import RenderRequest


class GatedExecutor:
    """Holds every render until `gate` is set; records priorities and promotions."""

    def __init__(self, refuse_promotions: int = 0) -> None:
        self.gate = asyncio.Event()
        self.queued: list[tuple[RenderRequest, Priority]] = []
        self.promoted: list[RenderRequest] = []
        self.refuse = refuse_promotions  # answer False this many times: the job was held

    async def start(self) -> None:
        pass

    async def stop(self) -> None:
        pass

    async def render(
        self, req: RenderRequest, priority: Priority = Priority.INTERACTIVE, key: str | None = None
    ) -> RenderOutput:
        self.queued.append((req, priority))
        await self.gate.wait()
        return RenderOutput(b"faces", 1.0, 1.0, 0)

    def promote(self, req: RenderRequest) -> bool:
        self.promoted.append(req)
        if self.refuse:
            self.refuse -= 1
            return False
        return True

    def status(self) -> ExecutorStatus:
        return ExecutorStatus([], {"interactive": 0, "batch": 0}, {"interactive": 1, "batch": 1})


class GatedStore(MemoryStore):
    """A memory store whose lookups numbered in `hold` wait for `gate`, like a slow disk."""

    def __init__(self, hold: set[int]) -> None:
        super().__init__(1 << 20)
        self.hold = hold
        self.calls = 0
        self.gate = asyncio.Event()

    async def get(self, key: str) -> StoredResult | None:
        n, self.calls = self.calls, self.calls + 1
        if n in self.hold:
            await self.gate.wait()
        return await super().get(key)


async def settle() -> None:
    for _ in range(10):
        await asyncio.sleep(0)


def test_interactive_caller_promotes_a_queued_batch_render() -> None:
    async def go() -> None:
        executor = GatedExecutor()
        service = RenderService(executor, MemoryStore(1 << 20))
        req = RenderRequest(size=8)
        batch = asyncio.ensure_future(service.get_or_render(req, priority=Priority.BATCH))
        await settle()
        assert [p for _, p in executor.queued] == [Priority.BATCH]
        same = RenderRequest(size=8)  # an equal request: same key, same flight
        interactive = asyncio.ensure_future(service.get_or_render(same))
        await settle()
        assert executor.promoted == [req]  # the flight's own request object
        executor.gate.set()
        b, i = await batch, await interactive
        assert (b.cache, i.cache) == ("miss", "hit") and b.key == i.key
        assert len(executor.queued) == 1  # rendered once
        assert not service._flights  # the flight's record goes with it

    asyncio.run(go())


def test_interactive_caller_before_the_job_is_queued_raises_its_priority() -> None:
    async def go() -> None:
        executor = GatedExecutor()
        store = GatedStore(hold={1})  # 0: the batch caller's lookup, 1: its flight's recheck
        service = RenderService(executor, store)
        batch = asyncio.ensure_future(
            service.get_or_render(RenderRequest(size=8), priority=Priority.BATCH)
        )
        await settle()
        assert executor.queued == []  # the flight waits on its second lookup
        interactive = asyncio.ensure_future(service.get_or_render(RenderRequest(size=8)))
        await settle()
        store.gate.set()
        await settle()
        executor.gate.set()
        b, i = await asyncio.gather(batch, interactive)
        assert [p for _, p in executor.queued] == [Priority.INTERACTIVE]
        assert executor.promoted == []  # nothing was queued to move
        assert (b.cache, i.cache) == ("miss", "hit")

    asyncio.run(go())


def test_a_refused_promotion_is_tried_again_by_the_next_interactive_caller() -> None:
    async def go() -> None:
        executor = GatedExecutor(refuse_promotions=1)
        service = RenderService(executor, MemoryStore(1 << 20))
        batch = asyncio.ensure_future(
            service.get_or_render(RenderRequest(size=8), priority=Priority.BATCH)
        )
        await settle()
        first = asyncio.ensure_future(service.get_or_render(RenderRequest(size=8)))
        await settle()
        second = asyncio.ensure_future(service.get_or_render(RenderRequest(size=8)))
        await settle()
        assert len(executor.promoted) == 2  # refused once (a slot held it), then moved
        third = asyncio.ensure_future(service.get_or_render(RenderRequest(size=8)))
        await settle()
        assert len(executor.promoted) == 2  # already interactive: nothing more to do
        executor.gate.set()
        await asyncio.gather(batch, first, second, third)

    asyncio.run(go())


def test_batch_caller_joining_an_interactive_flight_changes_nothing() -> None:
    async def go() -> None:
        executor = GatedExecutor()
        service = RenderService(executor, MemoryStore(1 << 20))
        first = asyncio.ensure_future(service.get_or_render(RenderRequest(size=8)))
        await settle()
        second = asyncio.ensure_future(
            service.get_or_render(RenderRequest(size=8), priority=Priority.BATCH)
        )
        await settle()
        executor.gate.set()
        await asyncio.gather(first, second)
        assert [p for _, p in executor.queued] == [Priority.INTERACTIVE]
        assert executor.promoted == []

    asyncio.run(go())
