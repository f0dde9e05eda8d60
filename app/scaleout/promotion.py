"""Promotion of a queued remote batch render, the Celery side of Executor.promote.

A message on the broker's batch list cannot be moved: kombu has no such operation, and
taking it out of the list would race with the workers' BRPOP. So the same job is sent again
on the interactive queue under a new task id, and both ids resolve the one waiter: whichever
copy a worker takes first renders and stores the result, and the other, taken later, finds
it in the shared tier and returns at once without rendering (task.render_task). A job
a worker has taken already (its delivery counter exists) is left alone: it is rendering.
"""

from __future__ import annotations

import asyncio
import logging
import uuid
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from renderer.request import RenderRequest

from ..workers.base import Priority
from .celery_app import DELIVERIES, QUEUES

if TYPE_CHECKING:
    import redis.asyncio

    from .results import ResultListener

log = logging.getLogger("cubeprobe.workers")

# (task id, body, key, queue, staged_body, promoted)
Send = Callable[[str, str, str, str, bool, bool], Awaitable[None]]


@dataclass
class QueuedJob:
    """A batch task this replica sent and waits for."""

    req: RenderRequest  # the object given to render(): promote() is asked about it
    body: str
    key: str
    task_id: str
    fut: asyncio.Future[dict[str, Any]]
    copies: list[str] = field(default_factory=list)  # task ids of its interactive copies
    promoted: bool = False
    staged_body: bool = False  # `body` is a summary, the request's body staged in Redis


class Promotions:
    def __init__(
        self,
        shared: redis.asyncio.Redis,
        results: ResultListener,
        send: Send,
        may_send: Callable[[Priority], bool],
    ) -> None:
        self.shared = shared  # where workers count deliveries (the shared tier's Redis)
        self.results = results
        self._send = send
        self._may_send = may_send  # broker up and room on that queue
        self._jobs: dict[int, QueuedJob] = {}  # id(req) -> its job
        self._copying: set[asyncio.Task[None]] = set()
        self.promoted = 0  # interactive copies sent

    def track(self, job: QueuedJob) -> None:
        self._jobs[id(job.req)] = job

    def untrack(self, job: QueuedJob) -> None:
        if self._jobs.get(id(job.req)) is job:
            del self._jobs[id(job.req)]
        for copy_id in job.copies:
            self.results.forget(copy_id)

    def promote(self, req: RenderRequest) -> bool:
        """Send an interactive copy of the batch job for `req` (the same object); False when
        this replica waits on no such job, or the interactive queue cannot take it now."""
        job = self._jobs.get(id(req))
        if job is None or job.req is not req or job.fut.done():
            return False
        if job.promoted:
            return True  # a copy is on its way
        if not self._may_send(Priority.INTERACTIVE):
            return False  # a later joiner tries again
        job.promoted = True
        copying = asyncio.ensure_future(self._copy(job))
        self._copying.add(copying)
        copying.add_done_callback(self._copying.discard)
        return True

    async def _copy(self, job: QueuedJob) -> None:
        from redis.exceptions import RedisError

        try:
            if await self.shared.exists(DELIVERIES + job.task_id):
                return  # a worker took it meanwhile: it is rendering
            if job.fut.done():
                return
            copy_id = uuid.uuid4().hex
            job.copies.append(copy_id)
            self.results.expect(copy_id, job.fut)
            queue = QUEUES[int(Priority.INTERACTIVE)]
            await self._send(copy_id, job.body, job.key, queue, job.staged_body, True)
            self.promoted += 1
            log.info("batch task %s promoted: interactive copy %s", job.task_id, copy_id)
        except (RedisError, OSError) as exc:
            job.promoted = False  # the batch task still stands; a later joiner may retry
            log.warning("could not promote batch task %s: %s", job.task_id, exc)

    async def stop(self) -> None:
        for task in self._copying:
            task.cancel()
        await asyncio.gather(*self._copying, return_exceptions=True)
