"""The worker pool used directly, as batch jobs would: priorities, the fair share, errors;
and the single-flight primitive on its own."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable

import pytest

from app.singleflight import SingleFlight
from app.workers import Priority, ProcessPool, QueueFull, RenderFailed
from app.workers.job_queue import Job, JobQueue
from app.workers.slot import FAILURES_BEFORE_REPLACING
from app.workers.worker import WorkerOptions
from renderer.request import RenderRequest
from tests.hooks import hooks_in_environ
from tests.waiting import wait_until_async


def _job(priority: Priority, size: int = 2) -> Job:
    return Job(RenderRequest(size=size), priority)


def _one_worker_pool(options: WorkerOptions | None = None) -> ProcessPool:
    return ProcessPool(
        workers=1,
        queue_size=4,
        batch_queue_size=4,
        deadline_s=30,
        recycle_after=100,
        retry_after_s=1,
        options=options,
    )


async def _ready(pool: ProcessPool) -> None:
    await wait_until_async(lambda: pool.status().ready, what="the pool ready")


def test_interactive_first_with_a_fair_share_for_batch() -> None:
    queue = JobQueue(
        {Priority.INTERACTIVE: 100, Priority.BATCH: 100}, retry_after_s=1, batch_every=3
    )
    for i in range(2):
        queue.put(_job(Priority.BATCH, size=100 + i))
    for i in range(7):
        queue.put(_job(Priority.INTERACTIVE, size=10 + i))
    order = []
    while (job := queue.take(timeout=0)) is not None:
        order.append(("I" if job.priority is Priority.INTERACTIVE else "B", job.req.size))
    # Three interactive, one batch, three interactive, one batch, the rest.
    assert [p for p, _ in order] == list("IIIBIIIBI")
    assert [s for p, s in order if p == "I"] == list(range(10, 17))  # FIFO within a level


def test_each_queue_has_its_own_bound() -> None:
    queue = JobQueue({Priority.INTERACTIVE: 1, Priority.BATCH: 2}, retry_after_s=7)
    queue.put(_job(Priority.INTERACTIVE))
    with pytest.raises(QueueFull) as info:
        queue.put(_job(Priority.INTERACTIVE))
    assert info.value.retry_after_s == 7
    queue.put(_job(Priority.BATCH))  # batch work does not use the interactive room
    queue.put(_job(Priority.BATCH))
    with pytest.raises(QueueFull):
        queue.put(_job(Priority.BATCH))
    assert queue.rejected == 2
    assert len(queue.close()) == 3
    assert queue.take(timeout=1) is None  # closed: no waiting


def test_pool_serves_interactive_before_waiting_batch_work() -> None:
    pool = _one_worker_pool()
    done: list[str] = []

    async def go() -> None:
        await pool.start()
        try:
            await _ready(pool)

            async def render(name: str, size: int, priority: Priority) -> None:
                out = await pool.render(RenderRequest(size=size), priority)
                assert out.data.startswith(b"\x89PNG") and out.render_ms > 0
                done.append(name)

            def status(state: str, **queued: int) -> Callable[[], bool]:
                def check() -> bool:
                    now = pool.status()
                    want = {**now.queued, **queued}
                    return now.workers[0].state == state and now.queued == want

                return check

            first = asyncio.create_task(render("first", 8, Priority.INTERACTIVE))
            await wait_until_async(status("busy", interactive=0), what="busy with `first`")
            batch = asyncio.create_task(render("batch", 9, Priority.BATCH))
            await wait_until_async(status("busy", batch=1), what="the batch job queued")
            late = asyncio.create_task(render("interactive", 10, Priority.INTERACTIVE))
            await asyncio.wait_for(asyncio.gather(first, batch, late), timeout=60)
            # A renderer exception fails that job only.
            with pytest.raises(RenderFailed):
                await pool.render(RenderRequest(size=100_000), Priority.INTERACTIVE)
            assert (await pool.render(RenderRequest(size=4))).data
        finally:
            await pool.stop()

    with hooks_in_environ({"CPTEST_RENDER_DELAY_S": "0.3"}):  # its workers sleep first
        asyncio.run(go())
    assert done == ["first", "interactive", "batch"]
    stats = pool.stats()
    assert stats["render_ok"] == 4 and stats["render_error"] == 1
    assert all(w.state == "stopped" for w in pool.status().workers)


def test_fork_is_refused() -> None:
    with pytest.raises(ValueError, match="fork"):
        ProcessPool(1, 1, 1, 1.0, 1, 1, start_method="fork")


def test_single_flight_shares_and_survives_a_cancelled_waiter() -> None:
    flights: SingleFlight[int] = SingleFlight()
    calls = 0

    async def work() -> int:
        nonlocal calls
        calls += 1
        await asyncio.sleep(0.1)
        return 42

    async def go() -> None:
        leader = asyncio.create_task(flights.run("k", work))
        await asyncio.sleep(0)
        followers = [asyncio.create_task(flights.run("k", work)) for _ in range(3)]
        await asyncio.sleep(0.02)
        leader.cancel()  # the first caller disconnects
        results = await asyncio.gather(*followers)
        assert results == [(42, False)] * 3
        with pytest.raises(asyncio.CancelledError):
            await leader
        assert flights.in_flight() == 0

    asyncio.run(go())
    assert calls == 1 and flights.shared == 3


def test_single_flight_does_not_cache_errors() -> None:
    flights: SingleFlight[int] = SingleFlight()
    attempts = 0

    async def flaky() -> int:
        nonlocal attempts
        attempts += 1
        await asyncio.sleep(0.01)
        if attempts == 1:
            raise RuntimeError("first try fails")
        return 7

    async def go() -> None:
        both = await asyncio.gather(
            flights.run("k", flaky), flights.run("k", flaky), return_exceptions=True
        )
        assert all(isinstance(r, RuntimeError) for r in both)  # one failure, shared
        assert await flights.run("k", flaky) == (7, True)  # the next call tries again

    asyncio.run(go())
    assert attempts == 2


def test_a_slot_that_cannot_start_leaves_work_to_the_healthy_ones(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from app.workers import slot as slot_module

    original = slot_module.Slot._start_worker

    def start(slot: slot_module.Slot) -> None:
        if slot.index == 1:  # this one never gets a GL context
            raise slot_module._WorkerStartError("no GL context (test)")
        original(slot)

    monkeypatch.setattr(slot_module.Slot, "_start_worker", start)
    pool = ProcessPool(
        workers=2, queue_size=16, batch_queue_size=4, deadline_s=30, recycle_after=100,
        retry_after_s=1,
    )  # fmt: skip

    async def go() -> None:
        await pool.start()
        try:
            deadline = time.monotonic() + 60
            while not pool.any_ready():
                assert time.monotonic() < deadline, pool.status()
                await asyncio.sleep(0.05)
            outs = await asyncio.wait_for(
                asyncio.gather(*(pool.render(RenderRequest(size=4 + i)) for i in range(8))), 60
            )
            assert all(out.data.startswith(b"\x89PNG") for out in outs)
        finally:
            await pool.stop()

    asyncio.run(go())


def test_promote_moves_a_waiting_batch_job_to_the_end_of_the_interactive_queue() -> None:
    queue = JobQueue({Priority.INTERACTIVE: 4, Priority.BATCH: 4}, retry_after_s=1)
    b1, b2, i1 = _job(Priority.BATCH, 101), _job(Priority.BATCH, 102), _job(Priority.INTERACTIVE)
    for job in (b1, b2, i1):
        queue.put(job)
    assert queue.promote(b2.req)
    assert not queue.promote(RenderRequest(size=102))  # an equal request is not that job
    assert queue.depth(Priority.INTERACTIVE) == 2 and queue.depth(Priority.BATCH) == 1
    assert [queue.take(timeout=0) for _ in range(3)] == [i1, b2, b1]
    assert b2.priority is Priority.INTERACTIVE
    assert not queue.promote(b2.req)  # taken: nothing to move


def test_a_worker_whose_renders_keep_failing_is_replaced() -> None:
    pool = _one_worker_pool()

    async def go() -> None:
        await pool.start()
        try:
            await _ready(pool)
            first = (await pool.render(RenderRequest(size=4))).worker_pid
            for _ in range(FAILURES_BEFORE_REPLACING):
                with pytest.raises(RenderFailed):
                    await pool.render(RenderRequest(size=4))
            again = (await pool.render(RenderRequest(size=4))).worker_pid
            assert again != first  # the probe render failed too: a fresh process took over
        finally:
            await pool.stop()

    with hooks_in_environ({"CPTEST_BROKEN_AFTER": "1"}):  # a GL context gone bad
        asyncio.run(go())
    stats = pool.stats()
    assert stats["restart_failing"] == 1 and stats.get("restart_crashed", 0) == 0


def test_requests_that_always_fail_do_not_replace_a_healthy_worker() -> None:
    pool = _one_worker_pool()

    async def go() -> None:
        await pool.start()
        try:
            await _ready(pool)
            first = (await pool.render(RenderRequest(size=4))).worker_pid
            bad = RenderRequest(size=100_000)  # unvalidated: the renderer raises
            for _ in range(2 * FAILURES_BEFORE_REPLACING):
                with pytest.raises(RenderFailed):
                    await pool.render(bad)
            assert (await pool.render(RenderRequest(size=4))).worker_pid == first
        finally:
            await pool.stop()

    asyncio.run(go())
    assert pool.stats().get("restart_failing", 0) == 0
