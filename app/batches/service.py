"""BatchService: what the routes call. Validation, persistence, runner and streams together."""

from __future__ import annotations

import asyncio
import logging
import secrets
import sqlite3
from collections.abc import AsyncIterator
from typing import Any

from renderer.limits import RenderLimits
from renderer.request import GltfRef
from renderer.validate import triangle_count

from ..http.request_body import INLINE_BYTES, MalformedJSON, parse_document
from ..images.service import ImageService
from ..render_service import RenderService
from ..scenes.service import SceneService
from ..validation_pool import ValidationPool, rebuild_error
from .archive import archive_stream
from .db import BatchDB, BatchRow, ItemRow
from .errors import BatchesUnavailable, BatchNotFound, BatchOutputTooLarge
from .expand import Item, expand, expand_body
from .hub import ProgressHub
from .runner import BatchRunner
from .settings import BatchSettings
from .sse import event_stream

log = logging.getLogger("cubeprobe.batches")

# Batches this small, in items and in body bytes, are validated on the event loop; others in
# a thread: one probe of a big mesh scene is as slow to validate as thousands of probes.
_INLINE_ITEMS = 64
_INLINE_BYTES = 256 * 1024


class BatchService:
    def __init__(
        self,
        db: BatchDB,
        runner: BatchRunner,
        hub: ProgressHub,
        render_service: RenderService,
        settings: BatchSettings,
        limits: RenderLimits,
        max_item_output_bytes: int,
        scenes: SceneService | None = None,
        images: ImageService | None = None,
    ) -> None:
        self.db = db
        self.images = images  # a batch's image background must be stored, as for /cubemap
        self.runner = runner
        self.hub = hub
        self.render_service = render_service
        self.settings = settings
        self.limits = limits
        self.max_item_output_bytes = max_item_output_bytes
        self.scenes = scenes
        self.available = False  # until start() opened the database

    async def start(self) -> None:
        try:
            await self.db.open()
        except (OSError, sqlite3.Error) as exc:
            # Like the result store, a bad data directory must not stop single renders.
            log.error("batches unavailable: cannot open %s: %s", self.db.path, exc)
            self.available = False
            return
        self.available = True
        await self.runner.start()

    async def stop(self) -> None:
        if self.available:
            await self.runner.stop()
        await self.db.close()

    def _check(self) -> None:
        if not self.available:
            raise BatchesUnavailable()

    async def create(self, data: Any, body_bytes: int | None = None) -> BatchRow:
        """Validate every item (ValidationError / BatchOutputTooLarge), store, start.
        `body_bytes` is the size of the JSON `data` came from; unknown, it is validated in
        a thread."""
        self._check()
        args = (
            data,
            self.limits,
            self.settings.batch_max_items,
            self.settings.batch_max_output_bytes,
            self.max_item_output_bytes,
        )
        probes = data.get("probes") if isinstance(data, dict) else None
        small = (
            body_bytes is not None
            and body_bytes <= _INLINE_BYTES
            and isinstance(probes, list)
            and len(probes) <= _INLINE_ITEMS
        )
        expanded = expand(*args) if small else await asyncio.to_thread(expand, *args)
        gltf = expanded.scene_model.gltf
        triangles = sum(triangle_count(obj) for obj in expanded.scene_model.objects)
        return await self._admit(expanded.scene, expanded.items, gltf, triangles)

    async def create_from_body(self, body: bytes, pool: ValidationPool) -> BatchRow:
        """As create, from the body's bytes: a big body is parsed and expanded in one of the
        validation processes, so neither holds the event loop's GIL."""
        self._check()
        if len(body) <= INLINE_BYTES:
            return await self.create(parse_document(body), body_bytes=len(body))
        status, value = await pool.run(
            expand_body,
            body,
            self.limits,
            self.settings.batch_max_items,
            self.settings.batch_max_output_bytes,
            self.max_item_output_bytes,
        )
        if status == "malformed":
            raise MalformedJSON(value)
        if status == "invalid":
            raise rebuild_error(value)
        if status == "too-large":
            raise BatchOutputTooLarge(value)
        scene_text, items, gltf, triangles = value
        return await self._admit(scene_text, items, gltf, triangles)

    async def _admit(
        self,
        scene: dict[str, Any] | str,
        items: list[Item],
        gltf: GltfRef | None,
        request_triangles: int,
    ) -> BatchRow:
        """Check a batch's glTF scene and pin it, then store and start the batch."""
        if self.images is not None:
            await self.images.check_scene_data(scene)
        if self.scenes is None and gltf is not None:
            raise ValueError("this server has no scene store")
        if self.scenes is None or gltf is None:
            return await self._store(scene, items)
        # Checked and pinned before it is stored: from here the scene cannot be evicted
        # until the runner has taken its own pin (and the batch has ended).
        await self.scenes.check_ref(gltf, request_triangles, self.limits)
        self.scenes.store.pin(gltf.id)
        try:
            return await self._store(scene, items, gltf.id)
        finally:
            self.scenes.store.unpin(gltf.id)

    async def _store(
        self, scene: dict[str, Any] | str, items: list[Item], scene_id: str | None = None
    ) -> BatchRow:
        batch_id = secrets.token_hex(16)
        try:
            row = await self.db.create(batch_id, scene, items)
        except (OSError, sqlite3.Error) as exc:
            # A database that opened but cannot be written now (read-only file or directory,
            # full disk): the documented 503, not a 500; single renders still work.
            log.error("batches unavailable: cannot write %s: %s", self.db.path, exc)
            raise BatchesUnavailable() from None
        self.runner.submit(batch_id, scene_id)
        return row

    async def get(self, batch_id: str) -> BatchRow:
        self._check()
        row = await self.db.get(batch_id)
        if row is None:
            raise BatchNotFound(batch_id)
        return row

    async def page(self, batch_id: str, offset: int, limit: int) -> tuple[BatchRow, list[ItemRow]]:
        row = await self.get(batch_id)
        return row, await self.db.items(batch_id, offset, limit)

    async def cancel(self, batch_id: str) -> BatchRow:
        self._check()
        try:
            row = await self.runner.cancel(batch_id)
        except (OSError, sqlite3.Error) as exc:
            log.error("batches unavailable: cannot write %s: %s", self.db.path, exc)
            raise BatchesUnavailable() from None
        if row is None:
            raise BatchNotFound(batch_id)
        return row

    async def events(self, batch_id: str) -> AsyncIterator[bytes]:
        await self.get(batch_id)  # 404 before the stream starts
        return event_stream(
            self.hub, batch_id, lambda: self.db.get(batch_id), self.settings.batch_heartbeat_s
        )

    async def archive(self, batch_id: str) -> AsyncIterator[bytes]:
        row = await self.get(batch_id)
        return archive_stream(self.db, self.render_service, batch_id, row.total)
