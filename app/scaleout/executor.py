"""CeleryExecutor: the Executor that sends renders to `cubeprobe worker`s through Redis.

A render is a Celery task on the `interactive` or `batch` queue (see celery_app.py); the
replica hears of its end through results.py, which also maps failures onto the
Executor errors (task_failure): Celery's time limit -> RenderTimeout (504), a request that
killed its worker twice -> RenderFailed (500). Redis unreachable -> BrokerUnavailable (503 +
Retry-After), or the local pool when the replica has one (`fallback`). An interactive caller
joining a queued batch render promotes it (promotion.py).

Inputs the task does not carry are staged in the shared Redis first (inputs.py):
an uploaded scene or image the request names, and the body of a summary (a request over
INLINE_BYTES: the task carries the summary, the worker expands it). A worker that does not
find one answers `missing`: it is staged again and the task sent once more. A scene or image
the worker refuses, or that this replica's store no longer has, is SceneRefused (422).

`status()` never does I/O: a background task refreshes a snapshot every second
(health.py: queue lengths, the worker processes' heartbeat keys, whether the broker
answers) and sweeps the result records.
"""

from __future__ import annotations

import asyncio
import time
import uuid
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from renderer.cache_key import cache_key
from renderer.pipeline import summary_body
from renderer.request import RenderRequest

from ..workers.base import (
    BrokerUnavailable,
    Executor,
    ExecutorStatus,
    Priority,
    QueueFull,
    RendererUnavailable,
    RenderOutput,
    RenderTimeout,
    SceneRefused,
    WorkerCrashed,
)
from .celery_app import QUEUES, make_celery
from .health import ClusterHealth
from .inputs import FIELDS, InputStager, InputUnknown, inputs_of
from .promotion import Promotions, QueuedJob
from .publish import task_envelope
from .reaper import Reaper
from .results import ResultListener, missing_input, task_failure

if TYPE_CHECKING:
    import redis.asyncio

    from ..store.redis_tier import RedisTier

_REFRESH_S = 1.0


class CeleryExecutor:
    def __init__(
        self,
        broker_url: str,
        tier: RedisTier,
        queue_size: int,
        batch_queue_size: int,
        deadline_s: float,
        retry_after_s: int,
        fallback: Executor | None = None,
        on_render: Callable[[RenderRequest, float, str], None] | None = None,
        on_remote: Callable[[float], None] | None = None,
        readers: Mapping[str, Callable[[str], bytes]] | None = None,
        input_ttl_s: float = 1800.0,
        task_lease_s: float = 4.0,
    ) -> None:
        import redis.asyncio

        self.broker_url = broker_url
        self.tier = tier
        self.capacity = {Priority.INTERACTIVE: queue_size, Priority.BATCH: batch_queue_size}
        self.deadline_s = deadline_s
        # queueing, two deliveries and slack: past this the task is presumed lost (504)
        self.wait_s = 4 * deadline_s + 10
        self.retry_after_s = retry_after_s
        self.fallback = fallback
        self._on_render = on_render
        self._on_remote = on_remote
        self.celery = make_celery(broker_url, deadline_s, results=False)
        self.redis: redis.asyncio.Redis = redis.asyncio.Redis.from_url(
            broker_url, socket_connect_timeout=1, socket_timeout=5
        )
        self.health = ClusterHealth(self.redis, broker_url, self.capacity)
        self.results = ResultListener(self.redis, self.health.down)
        self.reaper = Reaper(self.redis, task_lease_s)  # a lost worker's tasks put back
        self.promotions = Promotions(tier.client, self.results, self._publish, self._may_send)
        # inputs go to the shared tier's Redis, where the workers read results and inputs
        self.inputs = InputStager(tier.client, input_ttl_s, readers or {}, self.wait_s + 60)
        self._tasks: list[asyncio.Task[None]] = []
        self._counts: Counter[str] = Counter()

    # -- Executor ------------------------------------------------------------------------
    async def start(self) -> None:
        if self.fallback is not None:
            await self.fallback.start()
        await self._refresh()
        self._tasks = [
            asyncio.ensure_future(self._refresher()),
            asyncio.ensure_future(self.results.listen()),
        ]
        if self.health.broker_up:  # the first tasks' announcements are heard, not swept
            try:
                await asyncio.wait_for(self.results.subscribed.wait(), 2)
            except TimeoutError:
                pass

    async def stop(self) -> None:
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        await self.promotions.stop()
        await self.inputs.stop()
        self.results.fail_all(RendererUnavailable("the service is stopping"))
        if self.fallback is not None:
            await self.fallback.stop()
        await self.redis.aclose()

    def promote(self, req: RenderRequest) -> bool:
        if self.promotions.promote(req):
            return True
        return self.fallback.promote(req) if self.fallback is not None else False

    def status(self) -> ExecutorStatus:
        local = self.fallback.status() if self.fallback is not None else None
        counts = {**self._counts, **self.inputs.counts, "requeued_lost": self.reaper.requeued}
        return self.health.status(counts, local)

    def stage_upload(self, kind: str, ident: str) -> None:
        """After POST /scenes or /images: put the file into Redis for the workers now, so the
        first probe of it does not wait for that (returns at once)."""
        self.inputs.stage_soon(kind, ident)

    async def render(
        self, req: RenderRequest, priority: Priority = Priority.INTERACTIVE, key: str | None = None
    ) -> RenderOutput:
        try:
            return await self._render_remote(req, priority, key or cache_key(req))
        except BrokerUnavailable:
            if self.fallback is None:
                raise
            self._counts["fallback_local"] += 1
            return await self.fallback.render(req, priority, key)

    # -- the remote path ---------------------------------------------------------------
    async def _render_remote(
        self, req: RenderRequest, priority: Priority, key: str
    ) -> RenderOutput:
        """Stage the inputs, send the task; the worker stores the result under `key` in the
        shared tier. An input the worker did not find is staged again, the task sent again."""
        started = time.monotonic()
        queue = QUEUES[int(priority)]
        if not self.health.broker_up:  # seen down by the listener or the refresher
            raise BrokerUnavailable("the broker is unreachable")
        if self.health.depth(queue) >= self.capacity[priority]:
            self._counts["rejected"] += 1
            raise QueueFull(self.retry_after_s)
        source = summary_body(req)  # a summary: its body is staged, the task carries it
        body = req.model_dump_json()
        try:
            with _staging_errors():
                await self.inputs.prepare(inputs_of(req), key, source)
            meta = await self._send_and_wait(req, priority, key, body, source is not None)
            missing = missing_input(meta)
            if missing is not None:
                self._counts["input_missing"] += 1
                with _staging_errors():
                    await self.inputs.restage(*missing, source)
                meta = await self._send_and_wait(req, priority, key, body, source is not None)
                if missing_input(meta) is not None:
                    self._observe(req, started, "error")
                    raise RendererUnavailable(
                        f"{FIELDS[missing[0]]}: the input vanished from Redis twice before a "
                        "worker read it (is CUBEPROBE_INPUT_TTL_S shorter than the queue wait?)"
                    )
            return await self._outcome(req, key, meta, started)
        finally:
            if source is not None:
                await self.inputs.drop_body(key)

    async def _send_and_wait(
        self, req: RenderRequest, priority: Priority, key: str, body: str, staged_body: bool
    ) -> dict[str, Any]:
        """Send one task and wait for its metadata (or the sweep's record of it)."""
        from redis.exceptions import RedisError

        queue = QUEUES[int(priority)]
        task_id = uuid.uuid4().hex
        started = time.monotonic()
        fut = self.results.expect(task_id)
        job: QueuedJob | None = None
        try:
            try:
                await self._publish(task_id, body, key, queue, staged_body)
            except (RedisError, OSError) as exc:
                raise BrokerUnavailable(f"the broker is unreachable ({exc})") from exc
            if priority == Priority.BATCH:  # an interactive joiner may promote it
                job = QueuedJob(req, body, key, task_id, fut, staged_body=staged_body)
                self.promotions.track(job)
            try:
                return await asyncio.wait_for(asyncio.shield(fut), self.wait_s)
            except TimeoutError:
                self._observe(req, started, "timeout")
                raise RenderTimeout(f"no result from the workers in {self.wait_s:g} s") from None
        finally:
            self.results.forget(task_id)
            if job is not None:
                self.promotions.untrack(job)

    def _may_send(self, priority: Priority) -> bool:
        queue = QUEUES[int(priority)]
        return self.health.broker_up and self.health.depth(queue) < self.capacity[priority]

    async def _publish(
        self,
        task_id: str,
        body: str,
        key: str,
        queue: str,
        staged_body: bool = False,
        promoted: bool = False,
    ) -> None:
        """Push the task onto its queue (publish.py); marks the broker down on
        failure."""
        from redis.exceptions import RedisError

        kwargs: dict[str, Any] = {"reply": self.results.channel}
        if staged_body:  # only then: a worker of the version before takes the same task
            kwargs["staged_body"] = True
        if promoted:
            kwargs["promoted"] = True
        envelope = task_envelope(self.celery, task_id, [body, key], kwargs, queue, self.deadline_s)
        try:
            await self.redis.lpush(queue, envelope)
        except (RedisError, OSError) as exc:
            self.health.down(exc)
            raise
        self.health.sent[queue] += 1

    async def _outcome(
        self, req: RenderRequest, key: str, meta: dict[str, Any], started: float
    ) -> RenderOutput:
        failure = task_failure(meta, self.deadline_s)
        if failure is not None:
            outcome, exc = failure
            self._observe(req, started, outcome)
            raise exc
        result = meta["result"]
        stored = await self.tier.get_fresh(key)
        if stored is None:  # evicted at once (a tiny budget) or the tier is down
            self._observe(req, started, "crashed")
            raise WorkerCrashed("the rendered result could not be read from the shared tier")
        self._observe(req, started, "ok", (stored.render_ms + stored.encode_ms) / 1000)
        return RenderOutput(stored.data, stored.render_ms, stored.encode_ms, int(result["pid"]))

    def _observe(
        self, req: RenderRequest, started: float, outcome: str, worker_s: float = 0
    ) -> None:
        self._counts[f"render_{outcome}"] += 1
        if outcome == "ok":
            if self._on_render is not None:
                self._on_render(req, worker_s, outcome)
            if self._on_remote is not None:
                self._on_remote(time.monotonic() - started)

    # -- background: results and the snapshot ------------------------------------------
    async def _refresher(self) -> None:
        while True:
            await asyncio.sleep(_REFRESH_S)
            await self._refresh()

    async def _refresh(self) -> None:
        from redis.exceptions import RedisError

        try:
            await self.results.sweep()
            await self.reaper.reap(_REFRESH_S)
        except (RedisError, OSError) as exc:
            self.health.down(exc)
        await self.health.refresh()


@contextmanager
def _staging_errors() -> Iterator[None]:
    """A staging failure as the Executor error it means: an input this replica's store lost
    is SceneRefused (422), an unreachable Redis BrokerUnavailable (503)."""
    from redis.exceptions import RedisError

    try:
        yield
    except InputUnknown as exc:
        raise SceneRefused(exc.field, exc.message) from None
    except (RedisError, OSError) as exc:
        raise BrokerUnavailable(f"the shared Redis is unreachable ({exc})") from exc
