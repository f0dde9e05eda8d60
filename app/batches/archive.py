"""GET /batches/{id}/archive: every finished item, read from the store by key, then
manifest.json, streamed one member at a time.

An item whose stored result was evicted since it finished is rendered again through the
same service (renders are deterministic, so the bytes are the same): the store stays the
only copy of every result, bounded by its own settings, rather than a second pinned copy
per batch that would need its own clean-up.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator, Iterator

from renderer.request import Scene

from ..render_service import RenderService
from ..workers import Priority
from .db import BatchDB, ItemRow
from .expand import item_request
from .manifest import (
    MANIFEST_NAME,
    SH_PROBES_NAME,
    manifest_bytes,
    manifest_entry,
    member_name,
    sh_probe,
    sh_probes_bytes,
)
from .runner import error_text
from .zipstream import ZipStream

log = logging.getLogger("cubeprobe.batches")

_PAGE = 500
_THREAD_BYTES = 4 << 20  # CRC and copy of larger members off the event loop


class _Rerender:
    """Renders evicted items again; validates the batch's scene at most once."""

    def __init__(self, db: BatchDB, service: RenderService, batch_id: str) -> None:
        self.db, self.service, self.batch_id = db, service, batch_id
        self._scene: Scene | None = None

    async def data(self, item: ItemRow) -> bytes:
        found = await self.service.lookup(item.key)
        if found is not None:
            return found.data
        log.info("batch %s item %d was evicted; rendering it again", self.batch_id, item.index)
        if self._scene is None:
            raw = await self.db.scene(self.batch_id)
            self._scene = await asyncio.to_thread(Scene.model_validate, raw)
        req = item_request(await self.db.item_fields(self.batch_id, item.index), self._scene)
        outcome = await self.service.get_or_render(req, item.key, priority=Priority.BATCH)
        return outcome.result.data


async def _add(zip_: ZipStream, name: str, data: bytes) -> list[bytes] | Iterator[bytes]:
    if len(data) > _THREAD_BYTES:
        return await asyncio.to_thread(lambda: list(zip_.add(name, data)))
    return zip_.add(name, data)


async def archive_stream(
    db: BatchDB, service: RenderService, batch_id: str, total: int
) -> AsyncIterator[bytes]:
    zip_ = ZipStream()
    source = _Rerender(db, service, batch_id)
    probes: list[dict[str, object]] = []
    missing: list[dict[str, object]] = []
    sh_probes: list[dict[str, object]] = []
    offset = 0
    while page := await db.items(batch_id, offset, _PAGE):
        offset = page[-1].index + 1
        for item in page:
            brief = {"index": item.index, "name": item.name}
            if item.status != "done":
                missing.append({**brief, "status": item.status, "error": item.error})
                continue
            try:
                data = await source.data(item)
            except Exception as exc:  # cannot render it now: list it, keep the rest
                missing.append({**brief, "status": "unavailable", "error": error_text(exc)})
                continue
            for chunk in await _add(zip_, member_name(item.index, item.name, item.extension), data):
                yield chunk
            probes.append(manifest_entry(item.index, item.name, item.key, item.meta, len(data)))
            if (sh := sh_probe(probes[-1], data)) is not None:
                sh_probes.append(sh)
    if sh_probes:
        for chunk in zip_.add(SH_PROBES_NAME, sh_probes_bytes(sh_probes)):
            yield chunk
    for chunk in zip_.add(MANIFEST_NAME, manifest_bytes(total, probes, missing)):
        yield chunk
    for chunk in zip_.finish():
        yield chunk
