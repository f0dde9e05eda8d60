"""How a replica hears that its Celery tasks ended: one Redis pub/sub connection and a sweep.

Each replica listens on its own channel, `cubeprobe:done:<replica id>`, subscribed once and
named in every task it sends (no SUBSCRIBE and UNSUBSCRIBE per render): the task announces
its id and metadata there (the bytes are in the shared tier) as it stores the result. The
sweep, run every second, reads Celery's result records of all waiting tasks, which covers
what the task could not announce (its process was killed at the time limit) and a message
published while the connection was down.
"""

from __future__ import annotations

import asyncio
import json
import uuid
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..workers.base import (
    BrokerUnavailable,
    ExecutorError,
    RendererUnavailable,
    RenderFailed,
    RenderTimeout,
    SceneRefused,
    WorkerCrashed,
)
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
        self.channel = DONE + uuid.uuid4().hex  # the tasks' `reply`
        self._waiters: dict[str, asyncio.Future[dict[str, Any]]] = {}
        self.subscribed = asyncio.Event()

    def expect(
        self, task_id: str, fut: asyncio.Future[dict[str, Any]] | None = None
    ) -> asyncio.Future[dict[str, Any]]:
        """The future of `task_id`'s Celery metadata (status SUCCESS or FAILURE); `fut` when
        given (another copy of the same job: the first to end resolves it)."""
        if fut is None:
            fut = asyncio.get_running_loop().create_future()
        self._waiters[task_id] = fut
        return fut

    def forget(self, task_id: str) -> None:
        self._waiters.pop(task_id, None)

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
                await pubsub.subscribe(self.channel)
                async for message in pubsub.listen():
                    if message["type"] == "subscribe":
                        self.subscribed.set()
                    if message["type"] != "message":
                        continue
                    done = json.loads(message["data"])  # the task's own return value, as
                    # Celery's record would hold it
                    self.deliver(done["id"], {"status": "SUCCESS", "result": done["result"]})
            except (RedisError, OSError) as exc:
                self._on_lost(exc)
                self.fail_all(BrokerUnavailable(f"the broker connection was lost ({exc})"))
                await asyncio.sleep(0.5)
            finally:
                self.subscribed.clear()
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


def task_failure(meta: dict[str, Any], deadline_s: float) -> tuple[str, ExecutorError] | None:
    """What an ended task's metadata says went wrong, as (outcome label, the error to raise);
    None when it rendered (status ok)."""
    if meta.get("status") == "FAILURE":
        exc_type = (meta.get("result") or {}).get("exc_type", "")
        if exc_type in ("TimeLimitExceeded", "SoftTimeLimitExceeded"):
            return "timeout", RenderTimeout(f"the render passed {deadline_s:g} s; worker replaced")
        return "crashed", WorkerCrashed(f"the task failed in the worker ({exc_type})")
    result = meta.get("result") or {}
    status = result.get("status")
    if status == "ok":
        return None
    if status == "poison":
        deliveries = result["deliveries"]
        return "crashed", RenderFailed(f"the request killed its worker on {deliveries} deliveries")
    if status == "refused":  # the worker's importer refused the scene or image
        return "error", SceneRefused(str(result.get("field")), str(result.get("message")))
    if status == "unavailable":
        return "error", RendererUnavailable(str(result.get("message")))
    return "error", RenderFailed(str(result.get("message")))


def missing_input(meta: dict[str, Any]) -> tuple[str, str] | None:
    """(kind, id) of the input a worker did not find in Redis, from a task's metadata."""
    result = meta.get("result") if meta.get("status") != "FAILURE" else None
    if isinstance(result, dict) and result.get("status") == "missing":
        return str(result["kind"]), str(result["id"])
    return None
