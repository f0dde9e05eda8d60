"""Bounded two-level queue in front of the workers: interactive first, batch gets a fair share.

Worker slots are threads that block on `take`, so this is a threading structure, not asyncio.
Scene affinity: a job naming a glTF scene is left, by any other idle slot, to an idle slot
whose worker already holds that scene (its renderer keeps imported scenes hot); when no idle
slot holds it, any slot takes it.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Protocol

from renderer.request import RenderRequest

from .base import Priority, QueueFull, RenderOutput


class SceneHolder(Protocol):
    def holds(self, scene_id: str) -> bool:
        """Whether this slot's worker has rendered the scene recently (so holds it)."""
        ...


@dataclass
class Job:
    req: RenderRequest
    priority: Priority
    future: Future[RenderOutput] = field(default_factory=Future)
    enqueued_at: float = field(default_factory=time.monotonic)

    @property
    def scene(self) -> str | None:
        ref = self.req.scene.gltf
        return None if ref is None else ref.id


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
        self._idle: list[SceneHolder] = []  # slots waiting in take(), for scene affinity
        # Slots importing a scene ahead of its renders (a warm-up): its jobs wait for them.
        self._warming: list[SceneHolder] = []
        self._interrupted: set[int] = set()  # id() of waiting holders to wake (wake_idle)
        self.rejected = 0
        self.affinity_hits = 0  # jobs taken by a slot that held their scene

    def put(self, job: Job) -> None:
        with self._cond:
            if self._closed or len(self._queues[job.priority]) >= self._capacity[job.priority]:
                self.rejected += 1
                raise QueueFull(self._retry_after_s)
            self._queues[job.priority].append(job)
            self._cond.notify_all()  # the slot holding its scene must get to see it

    def requeue(self, job: Job) -> bool:
        """Put a job that was taken but not started back at the front; False once closed."""
        with self._cond:
            if self._closed:
                return False
            self._queues[job.priority].appendleft(job)
            self._cond.notify_all()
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
                    self._cond.notify_all()
                    return True
            return False

    def take(self, timeout: float, holder: SceneHolder | None = None) -> Job | None:
        """The next job for this slot, or None after `timeout` seconds or once closed."""
        deadline = time.monotonic() + timeout
        with self._cond:
            if holder is not None:
                self._idle.append(holder)
            try:
                while not self._closed:
                    job = self._pop(holder)
                    if job is not None:
                        return job
                    if holder is not None and id(holder) in self._interrupted:
                        self._interrupted.discard(id(holder))
                        return None
                    left = deadline - time.monotonic()
                    if left <= 0:
                        return None
                    self._cond.wait(left)
                return None
            finally:
                if holder is not None:
                    self._idle.remove(holder)
                    self._interrupted.discard(id(holder))
                    if any(self._queues.values()):
                        # A job this slot was holding back for itself is now anyone's.
                        self._cond.notify_all()

    def wake_idle(self) -> None:
        """Make the take() of every slot waiting now return None unless it finds a job, so
        that one of them does low-priority work (a scene warm-up) at once."""
        with self._cond:
            self._interrupted.update(id(h) for h in self._idle)
            self._cond.notify_all()

    def warming(self, holder: SceneHolder, on: bool) -> None:
        """While on, jobs for a scene the slot holds (the one it is importing) wait for it:
        the import they would redo elsewhere is already under way there."""
        with self._cond:
            if on:
                self._warming.append(holder)
            else:
                self._warming.remove(holder)
                self._cond.notify_all()  # its jobs are anyone's again if the warm-up failed

    def _kept_for_another(self, job: Job, holder: SceneHolder | None) -> bool:
        scene = job.scene
        if scene is None or (holder is not None and holder.holds(scene)):
            return False
        others = (*self._idle, *self._warming)
        return any(other is not holder and other.holds(scene) for other in others)

    def _pop(self, holder: SceneHolder | None) -> Job | None:
        interactive, batch = self._queues[Priority.INTERACTIVE], self._queues[Priority.BATCH]
        batch_turn = bool(batch) and (not interactive or self._since_batch >= self._batch_every)
        for queue in (batch, interactive) if batch_turn else (interactive, batch):
            for job in queue:
                if self._kept_for_another(job, holder):
                    continue
                queue.remove(job)
                if queue is batch:
                    self._since_batch = 0
                elif batch:
                    self._since_batch += 1
                if job.scene is not None and holder is not None and holder.holds(job.scene):
                    self.affinity_hits += 1
                return job
        return None

    def idle_slots(self) -> int:
        """Slots waiting for work now (a slot that just delivered a result is not yet one)."""
        with self._cond:
            return len(self._idle)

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
