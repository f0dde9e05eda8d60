"""Bounded two-level queue in front of the workers: interactive first, batch gets a fair share.

Worker slots are threads that block on `take`, so this is a threading structure, not asyncio.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from concurrent.futures import Future
from dataclasses import dataclass, field

from renderer.request import RenderRequest

from .base import Priority, QueueFull, RenderOutput


@dataclass
class Job:
    req: RenderRequest
    priority: Priority
    future: Future[RenderOutput] = field(default_factory=Future)
    enqueued_at: float = field(default_factory=time.monotonic)


class JobQueue:
    """`take` serves interactive jobs first; after `batch_every` interactive jobs in a row
    while batch work waits, one batch job goes, so batches progress under steady traffic."""

    def __init__(self, capacity: dict[Priority, int], retry_after_s: int, batch_every: int = 8):
        self._capacity = capacity
        self._retry_after_s = retry_after_s
        self._batch_every = batch_every
        self._queues: dict[Priority, deque[Job]] = {p: deque() for p in Priority}
        self._cond = threading.Condition()
        self._since_batch = 0
        self._closed = False
        self.rejected = 0

    def put(self, job: Job) -> None:
        with self._cond:
            if self._closed or len(self._queues[job.priority]) >= self._capacity[job.priority]:
                self.rejected += 1
                raise QueueFull(self._retry_after_s)
            self._queues[job.priority].append(job)
            self._cond.notify()

    def requeue(self, job: Job) -> bool:
        """Put a job that was taken but not started back at the front; False once closed."""
        with self._cond:
            if self._closed:
                return False
            self._queues[job.priority].appendleft(job)
            self._cond.notify()
            return True

    def promote(self, req: RenderRequest) -> bool:
        """Move the waiting batch job for `req` (the same object) to the end of the interactive
        queue, because an interactive caller now waits on it; False when none is waiting."""
        with self._cond:
            batch = self._queues[Priority.BATCH]
            for job in batch:
                if job.req is req:
                    batch.remove(job)
                    job.priority = Priority.INTERACTIVE
                    self._queues[Priority.INTERACTIVE].append(job)
                    self._cond.notify()
                    return True
            return False

    def take(self, timeout: float) -> Job | None:
        """The next job, or None after `timeout` seconds or once closed."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while not self._closed:
                job = self._pop()
                if job is not None:
                    return job
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)
            return None

    def _pop(self) -> Job | None:
        interactive, batch = self._queues[Priority.INTERACTIVE], self._queues[Priority.BATCH]
        if batch and (not interactive or self._since_batch >= self._batch_every):
            self._since_batch = 0
            return batch.popleft()
        if interactive:
            self._since_batch += 1 if batch else 0
            return interactive.popleft()
        return None

    def depth(self, priority: Priority) -> int:
        with self._cond:
            return len(self._queues[priority])

    def capacity(self, priority: Priority) -> int:
        return self._capacity[priority]

    def close(self) -> list[Job]:
        """Stop handing out jobs; returns those still waiting so the caller can fail them."""
        with self._cond:
            self._closed = True
            left = [job for q in self._queues.values() for job in q]
            for q in self._queues.values():
                q.clear()
            self._cond.notify_all()
            return left
