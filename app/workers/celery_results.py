"""How a replica hears that its Celery tasks ended: one Redis pub/sub connection and a sweep.

The task announces its metadata (the bytes are in the shared tier) on `cubeprobe:done:<id>`
as it stores the result; the sweep, run every second, reads Celery's result records of all
waiting tasks, which covers what the task could not announce (its process was killed at the
time limit) and a message published before our subscription.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from .base import BrokerUnavailable, RendererUnavailable
from .celery_app import DONE

if TYPE_CHECKING:
    import redis.asyncio

META = "celery-task-meta-"


class ResultListener:
    def __init__(
        self, client: redis.asyncio.Redis, on_lost: Callable[[BaseException], None]
    ) -> None:
        self.client = client
        self._on_lost = on_lost  # the connection failed: the broker is presumed down
        self._waiters: dict[str, asyncio.Future[dict[str, Any]]] = {}
        self._pubsub: Any = None

    def expect(self, task_id: str) -> asyncio.Future[dict[str, Any]]:
        """The future of `task_id`'s Celery metadata (status SUCCESS or FAILURE)."""
        fut: asyncio.Future[dict[str, Any]] = asyncio.get_running_loop().create_future()
        self._waiters[task_id] = fut
        return fut

    async def subscribe(self, task_id: str) -> None:
        if self._pubsub is not None:
            await self._pubsub.subscribe(DONE + task_id)

    async def forget(self, task_id: str) -> None:
        from redis.exceptions import RedisError

        self._waiters.pop(task_id, None)
        if self._pubsub is not None:
            try:
                await self._pubsub.unsubscribe(DONE + task_id)
            except (RedisError, OSError):
                pass

    def deliver(self, task_id: str, meta: dict[str, Any]) -> None:
        fut = self._waiters.get(task_id)
        if fut is None or fut.done():
            return
        if meta.get("status") in ("SUCCESS", "FAILURE"):
            fut.set_result(meta)

    def fail_all(self, exc: RendererUnavailable) -> None:
        for fut in self._waiters.values():
            if not fut.done():
                fut.set_exception(exc)

    async def listen(self) -> None:
        from redis.exceptions import RedisError

        while True:
            pubsub = self.client.pubsub()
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
                        self.deliver(channel[len(DONE) :], {"status": "SUCCESS", "result": result})
            except (RedisError, OSError) as exc:
                self._pubsub = None
                self._on_lost(exc)
                self.fail_all(BrokerUnavailable(f"the broker connection was lost ({exc})"))
                await asyncio.sleep(0.5)
            finally:
                self._pubsub = None
                try:
                    await pubsub.aclose()
                except (RedisError, OSError):
                    pass

    async def sweep(self) -> None:
        """Deliver the Celery records of waiting tasks whose message we missed (raises
        RedisError when the broker cannot be read)."""
        pending = [t for t, f in self._waiters.items() if not f.done()]
        if pending:
            records = await self.client.mget([META + t for t in pending])
            for task_id, raw in zip(pending, records, strict=True):
                if raw is not None:
                    self.deliver(task_id, json.loads(raw))
