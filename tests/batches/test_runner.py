"""The runner, database, archive and event stream in-process, with a fake executor that
counts renders per key: the rules the live tests rely on, each checked directly."""

from __future__ import annotations

import asyncio
import io
import json
import sqlite3
import zipfile
from collections import Counter
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from app.batches import runner as runner_module
from app.batches import service as service_module
from app.batches.db import BatchDB
from app.batches.hub import Event, ProgressHub
from app.batches.runner import LocalRunner
from app.batches.service import BatchService
from app.batches.settings import BatchSettings
from app.batches.sse import event_stream
from app.render_service import RenderService
from app.store import MemoryStore, StoredResult
from app.workers import ExecutorStatus, Priority, QueueFull, RenderFailed, RenderOutput
from renderer.cache_key import cache_key
from renderer.limits import RenderLimits
from renderer.request import RenderRequest
from tests.waiting import wait_until_async

from .conftest import grid_batch, mesh_scene

Failure = Callable[[RenderRequest, int], Exception | None]  # (request, attempt) -> raise this


class FakeExecutor:
    def __init__(self, delay: float = 0.005, fail: Failure | None = None) -> None:
        self.delay = delay
        self.fail = fail
        self.renders: Counter[str] = Counter()
        self.attempts: Counter[str] = Counter()
        self.priorities: set[Priority] = set()
        self.active = self.max_active = 0

    async def start(self) -> None:
        pass

    async def stop(self) -> None:
        pass

    async def render(
        self, req: RenderRequest, priority: Priority = Priority.INTERACTIVE, key: str | None = None
    ) -> RenderOutput:
        key = cache_key(req)
        self.attempts[key] += 1
        self.priorities.add(priority)
        self.active += 1
        self.max_active = max(self.max_active, self.active)
        try:
            await asyncio.sleep(self.delay)
            failure = self.fail(req, self.attempts[key]) if self.fail else None
            if failure is not None:
                raise failure
            self.renders[key] += 1
            return RenderOutput(key.encode(), 1.0, 1.0, 0)
        finally:
            self.active -= 1

    def promote(self, req: RenderRequest) -> bool:
        return False  # renders here never wait in a queue

    def status(self) -> ExecutorStatus:
        return ExecutorStatus([], {"interactive": 0, "batch": 0}, {"interactive": 1, "batch": 1})


@asynccontextmanager
async def batches(
    tmp_path: Path, executor: FakeExecutor, store: MemoryStore | None = None
) -> AsyncIterator[BatchService]:
    service = RenderService(executor, store or MemoryStore(1 << 30))
    db = BatchDB(tmp_path / "batches.sqlite3")
    hub = ProgressHub()
    limits = RenderLimits()
    runner = LocalRunner(db, service, hub, limits, in_flight=2, attempts=3, retry_delay_s=0.01)
    settings = BatchSettings(batch_heartbeat_s=0.05)
    batch_service = BatchService(db, runner, hub, service, settings, limits, 512 << 20)
    await batch_service.start()
    try:
        yield batch_service
    finally:
        await batch_service.stop()


async def ended(service: BatchService, batch_id: str, timeout: float = 60.0) -> Any:
    async def row_if_ended() -> Any:
        row = await service.get(batch_id)
        return row if row.ended else None

    return await wait_until_async(row_if_ended, timeout, f"batch {batch_id} ended", 0.005)


def test_every_item_renders_once_at_batch_priority_a_few_at_a_time(tmp_path: Path) -> None:
    async def main() -> None:
        executor = FakeExecutor()
        async with batches(tmp_path, executor) as service:
            row = await service.create(grid_batch((4, 3, 2)))
            final = await ended(service, row.id)
            assert (final.status, final.done, final.total) == ("done", 24, 24)
            assert sum(executor.renders.values()) == 24 and set(executor.renders.values()) == {1}
            assert executor.priorities == {Priority.BATCH}
            assert executor.max_active == 2

    asyncio.run(main())


def test_a_runner_error_still_ends_the_batch(tmp_path: Path, monkeypatch: Any) -> None:
    async def main() -> None:
        executor = FakeExecutor()
        async with batches(tmp_path, executor) as service:

            async def broken(batch_id: str) -> Any:
                raise RuntimeError("disk went away")

            monkeypatch.setattr(service.db, "work", broken)
            row = await service.create(grid_batch((2, 2, 1)))
            final = await ended(service, row.id, timeout=10)
            assert (final.status, final.failed, final.done) == ("failed", 4, 0)
            items = await service.db.items(row.id, 0, 10)
            assert {i.status for i in items} == {"failed"}
            assert all("internal-error" in (i.error or "") for i in items)

    asyncio.run(main())


def test_stored_items_are_done_without_rendering(tmp_path: Path) -> None:
    async def main() -> None:
        executor = FakeExecutor()
        store = MemoryStore(1 << 30)
        body = grid_batch((3, 1, 1))
        async with batches(tmp_path, executor, store) as service:
            first = await service.create(body)
            await ended(service, first.id)
            assert sum(executor.renders.values()) == 3
            again = await ended(service, (await service.create(body)).id)
            assert again.done == 3 and sum(executor.renders.values()) == 3

    asyncio.run(main())


def test_cancel_stops_pending_and_lets_running_finish(tmp_path: Path) -> None:
    async def main() -> None:
        executor = FakeExecutor(delay=0.05)
        async with batches(tmp_path, executor) as service:
            row = await service.create(grid_batch((5, 2, 2)))

            async def three_done() -> bool:
                return (await service.get(row.id)).done >= 3

            await wait_until_async(three_done, what="three items done", interval=0.005)
            cancelled = await service.cancel(row.id)
            assert cancelled.status == "cancelled" and cancelled.running <= 2
            final = await ended(service, row.id)
            renders = sum(executor.renders.values())
            await asyncio.sleep(0.2)
            assert sum(executor.renders.values()) == renders == final.done
            assert final.done + final.cancelled == 20 and final.failed == 0
            assert (await service.cancel(row.id)).done == final.done  # nothing changes

    asyncio.run(main())


def test_transient_failures_are_retried_and_real_ones_fail_the_item(tmp_path: Path) -> None:
    body = grid_batch((3, 1, 1))
    bad_x = body["grid"]["min"][0]  # item 0 always fails; the others fail once, then work

    def fail(req: RenderRequest, attempt: int) -> Exception | None:
        if req.position[0] == bad_x:
            return RenderFailed("boom")
        return QueueFull(1) if attempt == 1 else None

    async def main() -> None:
        executor = FakeExecutor(fail=fail)
        async with batches(tmp_path, executor) as service:
            row = await ended(service, (await service.create(body)).id)
            assert (row.status, row.done, row.failed) == ("failed", 2, 1)
            _, items = await service.page(row.id, 0, 10)
            assert items[0].status == "failed" and items[0].error is not None
            assert items[0].error.startswith("render-failed: the renderer failed")
            assert "boom" not in items[0].error  # internal messages stay in the log
            assert sorted(executor.attempts.values()) == [1, 2, 2]

    asyncio.run(main())


def test_restart_resumes_and_never_renders_a_stored_item(tmp_path: Path) -> None:
    """As after a kill -9: item 0 was rendering (claimed, not stored), item 1 was stored but
    its completion not yet recorded. A new runner renders item 0 and the rest, never 1."""
    body = grid_batch((4, 1, 1))

    async def main() -> None:
        store = MemoryStore(1 << 30)
        executor = FakeExecutor(delay=5.0)  # nothing finishes before the "crash"
        async with batches(tmp_path, executor, store) as service:
            row = await service.create(body)

            async def two_running() -> bool:
                return (await service.get(row.id)).running >= 2

            await wait_until_async(two_running, what="two items running", interval=0.005)
            _, items = await service.page(row.id, 0, 10)
        assert sum(executor.renders.values()) == 0
        result = StoredResult(b"stored", "image/png", "png", 1.0, 1.0, "x.png")
        await store.put(items[1].key, result)
        fresh = FakeExecutor()
        async with batches(tmp_path, fresh, store) as service:
            final = await ended(service, row.id)
            assert (final.status, final.done) == ("done", 4)
            assert items[1].key not in fresh.renders
            assert sum(fresh.renders.values()) == 3
            _, after = await service.page(row.id, 0, 10)
            assert after[1].bytes == len(b"stored")

    asyncio.run(main())


def test_archive_renders_evicted_items_again(tmp_path: Path) -> None:
    async def main() -> None:
        executor = FakeExecutor()
        store = MemoryStore(1 << 30)
        async with batches(tmp_path, executor, store) as service:
            row = await ended(service, (await service.create(grid_batch((3, 1, 1)))).id)
            _, items = await service.page(row.id, 0, 10)
            store._items.pop(items[2].key)  # evicted
            blob = b"".join([chunk async for chunk in await service.archive(row.id)])
            zf = zipfile.ZipFile(io.BytesIO(blob))
            doc = json.loads(zf.read("manifest.json"))
            assert doc["count"] == 3 and doc["missing"] == []
            assert zf.read(doc["probes"][2]["file"]) == items[2].key.encode()
            assert executor.renders[items[2].key] == 2

    asyncio.run(main())


def test_event_stream_heartbeats_and_ends(tmp_path: Path) -> None:
    async def main() -> None:
        executor = FakeExecutor(delay=10.0)
        async with batches(tmp_path, executor) as service:
            row = await service.create(grid_batch((1, 1, 1)))
            stream = event_stream(service.hub, row.id, lambda: service.db.get(row.id), 0.05)
            chunks = [await anext(stream), await anext(stream)]
            assert chunks[0].startswith(b"retry: ")
            assert chunks[1].startswith(b"event: progress\ndata: {")
            async with asyncio.timeout(5):  # the runner's own progress, then heartbeats
                while chunks[-1] != b": heartbeat\n\n":
                    chunks.append(await anext(stream))
            service.hub.publish(row.id, Event("end", {"status": "cancelled"}))
            rest = [chunk async for chunk in stream]
            assert rest[-1] == b'event: end\ndata: {"status":"cancelled"}\n\n'
            assert service.hub.listeners(row.id) == 0

    asyncio.run(main())


def _record_events(service: BatchService, monkeypatch: Any) -> list[tuple[str, Event]]:
    """Every event the runner publishes, as (batch id, event)."""
    events: list[tuple[str, Event]] = []
    publish = service.hub.publish

    def recording(batch_id: str, event: Event) -> None:
        events.append((batch_id, event))
        publish(batch_id, event)

    monkeypatch.setattr(service.hub, "publish", recording)
    return events


def _failing(original: Callable[..., Any], times: int) -> Callable[..., Any]:
    """`original`, but its first `times` calls raise as a full disk would."""
    calls = [0]

    def flaky(*args: Any) -> Any:
        calls[0] += 1
        if calls[0] <= times:
            raise sqlite3.OperationalError("database or disk is full")
        return original(*args)

    return flaky


def test_a_failed_claim_gives_its_slot_back(tmp_path: Path, monkeypatch: Any) -> None:
    async def main() -> None:
        executor = FakeExecutor()
        async with batches(tmp_path, executor) as service:
            runner = service.runner
            assert isinstance(runner, LocalRunner)
            # One failed claim per slot: had any kept its slot, the last batch would hang.
            monkeypatch.setattr(service.db, "_claim", _failing(service.db._claim, 2))
            for _ in range(2):
                failed = await ended(service, (await service.create(grid_batch((2, 1, 1)))).id)
                assert failed.status == "failed"
            final = await ended(service, (await service.create(grid_batch((3, 1, 1)))).id, 10)
            assert (final.status, final.done) == ("done", 3)
            assert runner._slots._value == runner.in_flight

    asyncio.run(main())


def test_a_failed_result_write_is_retried(tmp_path: Path, monkeypatch: Any) -> None:
    async def main() -> None:
        executor = FakeExecutor()
        async with batches(tmp_path, executor) as service:
            events = _record_events(service, monkeypatch)
            monkeypatch.setattr(service.db, "_finish", _failing(service.db._finish, 1))
            row = await service.create(grid_batch((3, 1, 1)))
            final = await ended(service, row.id, timeout=10)
            assert (final.status, final.done, final.failed, final.running) == ("done", 3, 0, 0)
            ends = [e for b, e in events if b == row.id and e.name == "end"]
            assert [e.data["status"] for e in ends] == ["done"]

    asyncio.run(main())


def test_an_unrecordable_result_fails_its_item_and_the_batch_ends(
    tmp_path: Path, monkeypatch: Any
) -> None:
    async def main() -> None:
        executor = FakeExecutor()
        async with batches(tmp_path, executor) as service:
            events = _record_events(service, monkeypatch)
            finish = service.db._finish

            def never_done_0(batch_id: str, index: int, status: str, *rest: Any) -> Any:
                if index == 0 and status == "done":
                    raise sqlite3.OperationalError("database is locked")
                return finish(batch_id, index, status, *rest)

            monkeypatch.setattr(service.db, "_finish", never_done_0)
            row = await service.create(grid_batch((3, 1, 1)))
            final = await ended(service, row.id, timeout=10)
            assert (final.status, final.done, final.failed, final.running) == ("failed", 2, 1, 0)
            items = await service.db.items(row.id, 0, 10)
            assert items[0].status == "failed" and "internal-error" in (items[0].error or "")
            assert [i.status for i in items[1:]] == ["done", "done"]
            ends = [e for b, e in events if b == row.id and e.name == "end"]
            assert len(ends) == 1 and (ends[0].data["done"], ends[0].data["failed"]) == (2, 1)

    asyncio.run(main())


def test_big_scenes_are_validated_and_keyed_off_the_event_loop(
    tmp_path: Path, monkeypatch: Any
) -> None:
    """One probe of a big mesh is as slow as thousands of probes: its expand() and the
    runner's SceneKeys must not block the loop. Small batches stay inline."""
    on_loop: dict[str, list[bool]] = {"expand": [], "keys": []}

    def in_loop() -> bool:
        try:
            asyncio.get_running_loop()
        except RuntimeError:
            return False
        return True

    expand = service_module.expand
    scene_keys = runner_module.SceneKeys

    def recording_expand(*args: Any) -> Any:
        on_loop["expand"].append(in_loop())
        return expand(*args)

    def recording_keys(scene: Any) -> Any:
        on_loop["keys"].append(in_loop())
        return scene_keys(scene)

    monkeypatch.setattr(service_module, "expand", recording_expand)
    monkeypatch.setattr(runner_module, "SceneKeys", recording_keys)

    async def main() -> None:
        async with batches(tmp_path, FakeExecutor()) as service:
            small = {k: v for k, v in grid_batch((1, 1, 1)).items() if k != "grid"}
            small["probes"] = [{"position": [0.0, 1.0, 0.0]}]
            await ended(service, (await service.create(small, len(json.dumps(small)))).id)
            big = {**small, "scene": mesh_scene(10_000)}
            size = len(json.dumps(big))
            assert size > 256 * 1024
            await ended(service, (await service.create(big, size)).id)

    asyncio.run(main())
    assert on_loop == {"expand": [True, False], "keys": [False, False]}


class GatedStore(MemoryStore):
    """A store whose writes wait for `release`; `entered` is set when one starts."""

    def __init__(self) -> None:
        super().__init__(1 << 30)
        self.entered = asyncio.Event()
        self.release = asyncio.Event()

    async def put(self, key: str, result: StoredResult) -> None:
        self.entered.set()
        await self.release.wait()
        await super().put(key, result)


def test_an_item_is_done_only_after_its_result_is_stored(tmp_path: Path) -> None:
    """The README's promise that makes kill -9 safe, checked with an explicit hook: while the
    store write of the only item is held, nothing may call that item done."""

    async def main() -> None:
        store = GatedStore()
        async with batches(tmp_path, FakeExecutor(), store) as service:
            row = await service.create(grid_batch((1, 1, 1)))
            async with asyncio.timeout(10):
                await store.entered.wait()  # rendered; its result is not stored yet
            _, items = await service.page(row.id, 0, 10)
            assert items[0].status == "running"
            assert (await service.get(row.id)).done == 0
            store.release.set()
            final = await ended(service, row.id)
            assert (final.status, final.done) == ("done", 1)
            assert store.peek(items[0].key) is not None

    asyncio.run(main())
