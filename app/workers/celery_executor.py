"""CeleryExecutor: the Executor that sends renders to `cubeprobe worker`s through Redis.

A render is a Celery task on the `interactive` or `batch` queue (see celery_app.py). The
replica hears of its end on one Redis pub/sub connection: the task announces its metadata
(the bytes are in the shared tier) on `cubeprobe:done:<id>` as it stores the result, and a
sweep every second reads Celery's result records of all waiting tasks, which covers what
the task could not announce (its process was killed at the time limit) and a message
published before our subscription. Failures map onto the Executor errors:
Celery's time limit -> RenderTimeout (504), a request that killed its worker twice ->
RenderFailed (500), Redis unreachable -> BrokerUnavailable (503 + Retry-After), or the local
pool when the replica has one (`fallback`).

`status()` never does I/O: a background task refreshes a snapshot every second (queue
lengths, the worker processes' heartbeat keys, whether the broker answers).
"""

from __future__ import annotations

import asyncio
import json
import logging
import time
import uuid
from collections import Counter
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from renderer.cache_key import cache_key
from renderer.request import RenderRequest

from .base import (
    BrokerUnavailable,
    Executor,
    ExecutorStatus,
    Priority,
    QueueFull,
    RendererUnavailable,
    RenderFailed,
    RenderOutput,
    RenderTimeout,
    WorkerCrashed,
    WorkerInfo,
)
from .celery_app import DONE, QUEUES, REGISTRY, TASK, make_celery

if TYPE_CHECKING:
    import redis.asyncio

    from ..store.redis_tier import RedisTier

log = logging.getLogger("cubeprobe.workers")

_META = "celery-task-meta-"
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
        self.celery = make_celery(broker_url, deadline_s)
        # Publishing must fail fast when Redis is gone (kombu would retry connecting forever)
        self.celery.conf.broker_transport_options = {
            **self.celery.conf.broker_transport_options,
            "max_retries": 1,
            "interval_start": 0,
            "interval_step": 0.2,
            "interval_max": 0.2,
        }
        self.redis: redis.asyncio.Redis = redis.asyncio.Redis.from_url(
            broker_url, socket_connect_timeout=1, socket_timeout=5
        )
        self._waiters: dict[str, asyncio.Future[dict[str, Any]]] = {}
        self._pubsub: Any = None
        self._tasks: list[asyncio.Task[None]] = []
        self._counts: Counter[str] = Counter()
        self._sent: Counter[str] = Counter()  # tasks sent since the last refresh, per queue
        self._snapshot = ExecutorStatus(
            workers=[], queued={p.name.lower(): 0 for p in Priority},
            capacity={p.name.lower(): n for p, n in self.capacity.items()},
        )  # fmt: skip
        self.broker_up = False

    # -- Executor ------------------------------------------------------------------------
    async def start(self) -> None:
        if self.fallback is not None:
            await self.fallback.start()
        await self._refresh()
        self._tasks = [
            asyncio.ensure_future(self._refresher()),
            asyncio.ensure_future(self._listen()),
        ]

    async def stop(self) -> None:
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        for fut in self._waiters.values():
            if not fut.done():
                fut.set_exception(RendererUnavailable("the service is stopping"))
        if self.fallback is not None:
            await self.fallback.stop()
        await self.redis.aclose()

    def promote(self, req: RenderRequest) -> bool:
        # A message on the batch list cannot be moved without scanning it; a waiting
        # interactive caller still gets it, at batch priority.
        return self.fallback.promote(req) if self.fallback is not None else False

    def status(self) -> ExecutorStatus:
        local = self.fallback.status() if self.fallback is not None else None
        snap = self._snapshot
        counters = dict(self._counts)
        deps = {"broker": "up" if self.broker_up else "down"}
        if local is None:
            return ExecutorStatus(snap.workers, snap.queued, snap.capacity, counters, deps)
        for name, n in local.counters.items():
            counters[name] = counters.get(name, 0) + n
        offset = len(snap.workers)
        workers = snap.workers + [
            WorkerInfo(offset + w.index, w.state, w.pid, w.renderer, w.renders, w.error)
            for w in local.workers
        ]
        # no remote workers are listed while the broker is down: the local ones then decide
        return ExecutorStatus(workers, snap.queued, snap.capacity, counters, deps)

    async def render(
        self, req: RenderRequest, priority: Priority = Priority.INTERACTIVE
    ) -> RenderOutput:
        try:
            return await self._render_remote(req, priority)
        except BrokerUnavailable:
            if self.fallback is None:
                raise
            self._counts["fallback_local"] += 1
            return await self.fallback.render(req, priority)

    # -- the remote path ---------------------------------------------------------------
    async def _render_remote(self, req: RenderRequest, priority: Priority) -> RenderOutput:
        from kombu.exceptions import OperationalError
        from redis.exceptions import RedisError

        queue = QUEUES[int(priority)]
        key = cache_key(req)  # the worker stores the result under it
        task_id = uuid.uuid4().hex
        started = time.monotonic()
        fut: asyncio.Future[dict[str, Any]] = asyncio.get_running_loop().create_future()
        self._waiters[task_id] = fut
        try:
            if not self.broker_up:  # seen down by the listener or the refresher (<= 1 s ago)
                raise BrokerUnavailable("the broker is unreachable")
            # The depth Redis had at the last refresh plus what this replica sent since: a
            # bound without a round trip per render (other replicas' sends show within 1 s).
            depth = self._snapshot.queued[queue] + self._sent[queue]
            if depth >= self.capacity[priority]:
                self._counts["rejected"] += 1
                raise QueueFull(self.retry_after_s)
            try:
                if self._pubsub is not None:
                    await self._pubsub.subscribe(DONE + task_id)
                body = req.model_dump_json()
                await asyncio.to_thread(self._send, task_id, body, key, queue)
                self._sent[queue] += 1
            except (RedisError, OSError, OperationalError) as exc:
                self._broker_down(exc)
                raise BrokerUnavailable(f"the broker is unreachable ({exc})") from exc
            try:
                meta = await asyncio.wait_for(asyncio.shield(fut), self.wait_s)
            except TimeoutError:
                self._observe(req, started, "timeout")
                raise RenderTimeout(f"no result from the workers in {self.wait_s:g} s") from None
            return await self._outcome(req, key, meta, started)
        finally:
            self._waiters.pop(task_id, None)
            if self._pubsub is not None:
                try:
                    await self._pubsub.unsubscribe(DONE + task_id)
                except (RedisError, OSError):
                    pass

    def _send(self, task_id: str, body: str, key: str, queue: str) -> None:
        self.celery.send_task(
            TASK,
            args=[body, key],
            task_id=task_id,
            exchange="",  # the default exchange: kombu pushes to the list `queue` directly,
            routing_key=queue,  # without reading the exchange's bindings from Redis first
            time_limit=self.deadline_s,
            retry=False,
        )

    async def _outcome(
        self, req: RenderRequest, key: str, meta: dict[str, Any], started: float
    ) -> RenderOutput:
        if meta.get("status") == "FAILURE":
            exc_type = (meta.get("result") or {}).get("exc_type", "")
            if exc_type in ("TimeLimitExceeded", "SoftTimeLimitExceeded"):
                self._observe(req, started, "timeout")
                raise RenderTimeout(f"the render passed {self.deadline_s:g} s; worker replaced")
            self._observe(req, started, "crashed")
            raise WorkerCrashed(f"the task failed in the worker ({exc_type})")
        result = meta.get("result") or {}
        status = result.get("status")
        if status == "poison":
            self._observe(req, started, "crashed")
            raise RenderFailed(
                f"the request killed its worker on {result['deliveries']} deliveries"
            )
        if status == "unavailable":
            self._observe(req, started, "error")
            raise RendererUnavailable(str(result.get("message")))
        if status != "ok":
            self._observe(req, started, "error")
            raise RenderFailed(str(result.get("message")))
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
    def _broker_down(self, exc: BaseException) -> None:
        if self.broker_up:
            log.error("broker unreachable: %s", exc)
        self.broker_up = False

    def _deliver(self, task_id: str, meta: dict[str, Any]) -> None:
        fut = self._waiters.get(task_id)
        if fut is None or fut.done():
            return
        if meta.get("status") in ("SUCCESS", "FAILURE"):
            fut.set_result(meta)

    def _fail_waiters(self, exc: BaseException) -> None:
        for fut in self._waiters.values():
            if not fut.done():
                fut.set_exception(BrokerUnavailable(f"the broker connection was lost ({exc})"))

    async def _listen(self) -> None:
        from redis.exceptions import RedisError

        while True:
            pubsub = self.redis.pubsub()
            try:
                await pubsub.subscribe("cubeprobe:executor")  # a channel, so listen() blocks
                self._pubsub = pubsub
                for task_id in list(self._waiters):  # subscribed before this connection
                    await pubsub.subscribe(DONE + task_id)
                async for message in pubsub.listen():
                    if message["type"] != "message":
                        continue
                    channel = message["channel"]
                    channel = channel.decode() if isinstance(channel, bytes) else channel
                    if channel.startswith(DONE):  # the task's own return value, as Celery's
                        result = json.loads(message["data"])  # record would hold it
                        self._deliver(channel[len(DONE) :], {"status": "SUCCESS", "result": result})
            except (RedisError, OSError) as exc:
                self._pubsub = None
                self._broker_down(exc)
                self._fail_waiters(exc)
                await asyncio.sleep(0.5)
            finally:
                self._pubsub = None
                try:
                    await pubsub.aclose()
                except (RedisError, OSError):
                    pass

    async def _refresher(self) -> None:
        while True:
            await asyncio.sleep(_REFRESH_S)
            await self._refresh()

    async def _refresh(self) -> None:
        from redis.exceptions import RedisError

        try:
            pending = [t for t, f in self._waiters.items() if not f.done()]
            if pending:  # the sweep: records whose message we missed
                for task_id, raw in zip(
                    pending, await self.redis.mget([_META + t for t in pending]), strict=True
                ):
                    if raw is not None:
                        self._deliver(task_id, json.loads(raw))
            sent = Counter(self._sent)
            async with self.redis.pipeline(transaction=False) as pipe:
                for name in QUEUES:
                    pipe.llen(name)
                queued = [int(n) for n in await pipe.execute()]
            self._sent -= sent  # those are in `queued` now (or already taken)
            names = [k async for k in self.redis.scan_iter(match=REGISTRY + "*", count=1000)]
            infos = [json.loads(v) for v in await self.redis.mget(names) if v] if names else []
        except (RedisError, OSError) as exc:
            self._broker_down(exc)
            self._snapshot = ExecutorStatus([], self._snapshot.queued, self._snapshot.capacity)
            return
        if not self.broker_up:
            log.info("broker reachable at %s", _redacted(self.broker_url))
        self.broker_up = True
        infos.sort(key=lambda i: (i["host"], i["pid"]))
        workers = [
            WorkerInfo(n, i["state"], i["pid"], i["renderer"], i["renders"], i.get("error"))
            for n, i in enumerate(infos)
        ]
        self._snapshot = ExecutorStatus(
            workers,
            {p.name.lower(): queued[int(p)] for p in Priority},
            {p.name.lower(): n for p, n in self.capacity.items()},
        )


def _redacted(url: str) -> str:
    """The URL without its password, for logs and /readyz."""
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    if parts.password:
        netloc = f"{parts.username or ''}:***@{parts.hostname}"
        if parts.port:
            netloc += f":{parts.port}"
        return parts._replace(netloc=netloc).geturl()
    return url
