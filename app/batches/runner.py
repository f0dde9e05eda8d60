"""The job runner: takes batches from the database to the render service, item by item.

`BatchRunner` is the interface the rest of the package uses; `LocalRunner` runs batches in
this process. A distributed runner would take batch ids from a queue instead of tasks, and
keep the same rules, which are what makes restarts safe:

- an item is recorded done only after get_or_render returned, i.e. after the store write;
- an item whose key is already stored is recorded done without rendering (a re-run, or a
  resume after a kill -9, renders only what is missing);
- at most `in_flight` batch items are handed to the executor at once, all batches together,
  at Priority.BATCH, which queues them behind interactive jobs (but one in every eight, see
  JobQueue): an interactive request waits for the batch renders already running and at most
  one queued batch job per eight interactive ones, never for a whole batch.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Awaitable, Callable
from typing import Any, Protocol, TypeVar

from pydantic import ValidationError

from renderer.limits import RenderLimits
from renderer.request import RenderRequest, Scene
from renderer.validate import error_lines, validate_request

from ..http.errors import rule_for
from ..render_service import RenderService
from ..store.content import ContentStore
from ..workers import ExecutorError, Priority, QueueFull, RendererUnavailable, WorkerCrashed
from . import views
from .db import BatchDB, BatchRow
from .hub import Event, ProgressHub
from .keys import SceneKeys

log = logging.getLogger("cubeprobe.batches")

_TRANSIENT: tuple[type[Exception], ...] = (QueueFull, WorkerCrashed, RendererUnavailable)
T = TypeVar("T")
_UNRECORDED = "internal-error: the item's result could not be recorded"


class BatchRunner(Protocol):
    async def start(self) -> None:
        """Resume every unfinished batch found in the database."""
        ...

    async def stop(self) -> None:
        """Stop taking items; items in flight stay 'running' and resume on the next start."""
        ...

    def submit(self, batch_id: str, scene_id: str | None = None) -> None:
        """Start (or resume) a batch already stored in the database; `scene_id`, the glTF
        scene it uses, is kept from eviction until the batch ends."""
        ...

    async def cancel(self, batch_id: str) -> BatchRow | None:
        """Cancel the items that have not started; None for an unknown batch."""
        ...


def error_text(exc: BaseException) -> str:
    """The public form of an item's failure, as the single request would have been told."""
    rule = rule_for(exc)
    return f"{rule.slug}: {rule.public or str(exc) or rule.title}"


def _scene_and_keys(raw: dict[str, Any]) -> tuple[Scene, SceneKeys]:
    scene = Scene.model_validate(raw)
    return scene, SceneKeys(scene)


class LocalRunner:
    def __init__(
        self,
        db: BatchDB,
        service: RenderService,
        hub: ProgressHub,
        limits: RenderLimits,
        in_flight: int,
        attempts: int = 3,
        retry_delay_s: float = 1.0,
        scenes: ContentStore | None = None,
    ) -> None:
        self.db = db
        self.scenes = scenes
        self._pinned: dict[str, str] = {}  # batch id -> scene id pinned while it runs
        self.service = service
        self.hub = hub
        self.limits = limits
        self.in_flight = in_flight
        self.attempts = attempts
        self.retry_delay_s = retry_delay_s
        self._slots = asyncio.Semaphore(in_flight)
        self._tasks: dict[str, asyncio.Task[None]] = {}  # one per batch
        self._items: set[asyncio.Task[None]] = set()  # one per item rendering
        self._cancelled: set[str] = set()

    # -- BatchRunner ---------------------------------------------------------------------
    async def start(self) -> None:
        resumed = await self.db.recover()
        if resumed:
            log.info("resuming %d unfinished batches", len(resumed))
        for batch_id in resumed:
            self.submit(batch_id)

    async def stop(self) -> None:
        # Item tasks too: left running they would see the executor stop and record their
        # items failed, instead of leaving them 'running' to resume on the next start.
        tasks = [*self._tasks.values(), *self._items]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    def submit(self, batch_id: str, scene_id: str | None = None) -> None:
        if batch_id in self._tasks:
            return
        self._pin(batch_id, scene_id)
        task = asyncio.create_task(self._run(batch_id), name=f"cubeprobe-batch-{batch_id}")
        self._tasks[batch_id] = task
        task.add_done_callback(lambda t: self._done(batch_id, t))

    async def cancel(self, batch_id: str) -> BatchRow | None:
        if batch_id in self._tasks:
            self._cancelled.add(batch_id)  # the task's loop stops taking items
        row = await self.db.cancel(batch_id)
        if row is not None:
            self.hub.publish(batch_id, Event("progress", views.progress(row, None)))
            if row.ended and batch_id not in self._tasks:
                self.hub.publish(batch_id, Event("end", views.progress(row, None)))
        return row

    # -- one batch -----------------------------------------------------------------------
    def _pin(self, batch_id: str, scene_id: str | None) -> None:
        if self.scenes is not None and scene_id is not None and batch_id not in self._pinned:
            self.scenes.pin(scene_id)
            self._pinned[batch_id] = scene_id

    def _done(self, batch_id: str, task: asyncio.Task[None]) -> None:
        scene_id = self._pinned.pop(batch_id, None)
        if scene_id is not None and self.scenes is not None:
            self.scenes.unpin(scene_id)
        self._tasks.pop(batch_id, None)
        self._cancelled.discard(batch_id)
        if not task.cancelled() and task.exception() is not None:
            log.error("batch %s stopped on an error", batch_id, exc_info=task.exception())

    async def _run(self, batch_id: str) -> None:
        try:
            await self._run_items(batch_id)
        except Exception:
            # An unexpected error (a database fault, a stored scene the limits now refuse):
            # fail what is left so the batch ends and its event streams close.
            log.exception("batch %s stopped on an error", batch_id)
            row = await self.db.fail_unfinished(batch_id, "internal-error: the batch runner failed")
            if row is not None:
                self.hub.publish(batch_id, Event("end", views.progress(row, None)))

    async def _run_items(self, batch_id: str) -> None:
        row = await self.db.start(batch_id)
        if row is None:
            return
        self.hub.publish(batch_id, Event("progress", views.progress(row, None)))
        work = await self.db.work(batch_id)
        # Both walk the whole scene (a mesh may be megabytes): off the event loop.
        scene, keys = await asyncio.to_thread(_scene_and_keys, work.scene)
        if scene.gltf is not None:
            self._pin(batch_id, scene.gltf.id)  # a resumed batch: pinned once its scene is read
        rendering: set[asyncio.Task[None]] = set()
        unrecorded: set[int] = set()  # items whose result _record could not write
        for index, fields in work.items:
            if batch_id in self._cancelled:
                break
            try:
                light = validate_request(fields, self.limits)  # limits may have changed
            except ValidationError as exc:
                error = "invalid-request: " + "; ".join(error_lines(exc)[:3])
                await self._finish(batch_id, index, "failed", error=error)
                continue
            key = keys.key(light)  # recomputed: the conventions may have changed since
            found = await self.service.lookup(key)
            if found is not None:
                await self._finish(batch_id, index, "done", nbytes=len(found.data), key=key)
                continue
            await self._slots.acquire()
            try:
                claimed = batch_id not in self._cancelled and await self.db.claim(batch_id, index)
            except BaseException:
                self._slots.release()  # a failed claim must not keep the slot for good
                raise
            if not claimed:
                self._slots.release()
                continue
            req = light.model_copy(update={"scene": scene})
            task = asyncio.create_task(self._render(batch_id, index, req, key, unrecorded))
            rendering.add(task)
            self._items.add(task)
            task.add_done_callback(rendering.discard)
            task.add_done_callback(self._items.discard)
        if rendering:
            await asyncio.gather(*rendering, return_exceptions=True)
        for index in sorted(unrecorded):
            # Left 'running', the item would keep the batch from ever ending. If this write
            # fails too, _run fails what is left.
            await self._finish(batch_id, index, "failed", error=_UNRECORDED)
        row = await self.db.close_batch(batch_id)
        if row is not None and row.ended:
            self.hub.publish(batch_id, Event("end", views.progress(row, None)))

    async def _render(
        self, batch_id: str, index: int, req: RenderRequest, key: str, unrecorded: set[int]
    ) -> None:
        """Render one claimed item; its slot (taken by the loop) is given back as soon as
        the render is over, before the database write, to keep the workers fed. An item
        whose result cannot be written goes into `unrecorded` for the batch task."""
        try:
            nbytes, error = await self._attempts(batch_id, index, req, key)
        finally:
            self._slots.release()
        if error is not None:
            recorded = await self._record(batch_id, index, "failed", error=error)
        else:
            # get_or_render returned: the result is in the store (or the store refused it,
            # and the archive will render it again); only now is the item done.
            recorded = await self._record(batch_id, index, "done", nbytes=nbytes, key=key)
        if not recorded:
            unrecorded.add(index)

    async def _retrying(
        self,
        call: Callable[[], Awaitable[T]],
        retry_on: tuple[type[Exception], ...],
        what: str | None = None,
    ) -> T:
        """call(), tried up to `attempts` times with doubling waits while it raises one of
        `retry_on` (each retry logged when `what` is given); the last error propagates."""
        delay = self.retry_delay_s
        for _ in range(self.attempts - 1):
            try:
                return await call()
            except retry_on as exc:
                if what is not None:
                    log.warning("%s failed (%s), retrying", what, exc)
                await asyncio.sleep(delay)  # back off, do not pile on
                delay *= 2
        return await call()

    async def _record(
        self,
        batch_id: str,
        index: int,
        status: str,
        error: str | None = None,
        nbytes: int | None = None,
        key: str | None = None,
    ) -> bool:
        """_finish, retried: a database fault (disk full, locked) is often brief. False
        once every attempt failed."""
        try:
            await self._retrying(
                lambda: self._finish(batch_id, index, status, error, nbytes, key),
                (Exception,),
                f"batch {batch_id} item {index}: recording",
            )
            return True
        except Exception:
            log.exception("batch %s item %d: cannot record it %s", batch_id, index, status)
            return False

    async def _attempts(
        self, batch_id: str, index: int, req: RenderRequest, key: str
    ) -> tuple[int, str | None]:
        """(bytes, None) once rendered, or (0, public error); retries 503-like failures."""
        try:
            outcome = await self._retrying(
                lambda: self.service.get_or_render(req, key, priority=Priority.BATCH), _TRANSIENT
            )
            return len(outcome.result.data), None
        except ExecutorError as exc:  # the transient ones too, once the attempts are spent
            return 0, error_text(exc)
        except Exception as exc:  # a bug must fail one item, not the batch
            log.exception("batch %s item %d failed", batch_id, index)
            return 0, error_text(exc)

    async def _finish(
        self,
        batch_id: str,
        index: int,
        status: str,
        error: str | None = None,
        nbytes: int | None = None,
        key: str | None = None,
    ) -> None:
        changed = await self.db.finish(batch_id, index, status, error, nbytes, key)
        if changed is not None:
            batch, item = changed
            self.hub.publish(batch_id, Event("progress", views.progress(batch, item)))
