"""ProcessPool: the local Executor. N worker processes, each owning one GL context.

One slot thread per worker (slot.py) sends it a job, waits on its pipe with the deadline, and
replaces the process when it dies, overruns or has done `recycle_after` renders. Threads (not
the event loop, not the shared thread pool) do the blocking pipe work, so the loop stays free;
the parent never touches GL. Workers start with "spawn" (or "forkserver"): forking a process
that has threads or a GL context is unsafe.
"""

from __future__ import annotations

import asyncio
import multiprocessing
import threading
from collections import Counter
from collections.abc import Callable
from multiprocessing.context import ForkServerContext, SpawnContext
from typing import cast

from renderer.request import RenderRequest

from .base import ExecutorStatus, Priority, RendererUnavailable, RenderOutput
from .job_queue import Job, JobQueue
from .slot import Slot
from .warmup import Warmups
from .worker import WorkerOptions

# (request, seconds, outcome) after every render attempt; outcome is ok|error|timeout|crashed.
RenderObserver = Callable[[RenderRequest, float, str], None]


class ProcessPool:
    """Executor backed by local worker processes; see the module docstring."""

    def __init__(
        self,
        workers: int,
        queue_size: int,
        batch_queue_size: int,
        deadline_s: float,
        recycle_after: int,
        retry_after_s: int,
        start_timeout_s: float = 60.0,
        start_method: str = "spawn",
        options: WorkerOptions | None = None,
        on_render: RenderObserver | None = None,
    ) -> None:
        if start_method == "fork":
            raise ValueError("'fork' is unsafe with threads and GL contexts")
        self.ctx = cast(SpawnContext | ForkServerContext, multiprocessing.get_context(start_method))
        self.deadline_s = deadline_s
        self.recycle_after = recycle_after
        self.start_timeout_s = start_timeout_s
        self.options = options or WorkerOptions()
        self.queue = JobQueue(
            {Priority.INTERACTIVE: queue_size, Priority.BATCH: batch_queue_size}, retry_after_s
        )
        self.stopping = False
        self._on_render = on_render
        self._counts: Counter[str] = Counter()
        self._lock = threading.Lock()
        self.warmups = Warmups()  # scenes to import when a worker is idle (after POST /scenes)
        self._slots = [Slot(self, i) for i in range(workers)]

    def any_ready(self) -> bool:
        """Whether some worker has a GL context and can take work."""
        return any(slot.state in ("ready", "busy") for slot in self._slots)

    # -- Executor ----------------------------------------------------------------------
    async def start(self) -> None:
        for slot in self._slots:
            slot.thread.start()

    async def stop(self) -> None:
        self.stopping = True
        for job in self.queue.close():
            if job.future.set_running_or_notify_cancel():
                job.future.set_exception(RendererUnavailable("the service is stopping"))
        await asyncio.to_thread(self._join)

    def _join(self) -> None:
        for slot in self._slots:
            slot.thread.join(timeout=max(10.0, self.deadline_s + 5))

    async def render(
        self, req: RenderRequest, priority: Priority = Priority.INTERACTIVE, key: str | None = None
    ) -> RenderOutput:
        job = Job(req, priority)
        self.queue.put(job)  # raises QueueFull
        return await asyncio.wrap_future(job.future)

    def warm_scene(self, scene_id: str) -> None:
        """Have one worker import this stored scene when it is idle, so its first probe finds
        it hot (warmup.py); returns at once. Nothing without a scene cache budget."""
        if self.options.scene_cache_bytes <= 0 or self.stopping:
            return
        if any(slot.holds(scene_id) for slot in self._slots):
            self.count("warmup_hit")  # a worker has it: its renders go there anyway
            return
        if not self.warmups.post(scene_id):
            self.count("warmup_dropped")
        self.queue.wake_idle()

    def promote(self, req: RenderRequest) -> bool:
        return self.queue.promote(req)

    def status(self) -> ExecutorStatus:
        return ExecutorStatus(
            workers=[slot.info() for slot in self._slots],
            queued={p.name.lower(): self.queue.depth(p) for p in Priority},
            capacity={p.name.lower(): self.queue.capacity(p) for p in Priority},
            counters=self.stats(),
        )

    # -- bookkeeping (called from slot threads) ---------------------------------------
    def count(self, name: str) -> None:
        with self._lock:
            self._counts[name] += 1

    def observe(self, req: RenderRequest, seconds: float, outcome: str) -> None:
        self.count(f"render_{outcome}")
        if self._on_render is not None:
            self._on_render(req, seconds, outcome)

    def stats(self) -> dict[str, int]:
        """render_ok|error|timeout|crashed, restart_crashed|deadline|recycled|failing,
        start_failed, rejected, scene_affinity_hits, scene_imports_render (renders that had
        to import their scene), warmup_<outcome> (warmup.OUTCOMES)."""
        with self._lock:
            counts = dict(self._counts)
        counts["rejected"] = self.queue.rejected
        counts["scene_affinity_hits"] = self.queue.affinity_hits
        return counts
