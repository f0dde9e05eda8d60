"""One upload path for scenes and images: check the media type, stream the body to a
temporary file within a byte limit while hashing it (the id is the SHA-256 hex of the bytes
as uploaded), then store it under that id unless it is stored already. Each caller passes
what differs: its media types, its exceptions (their messages and the failure table rows
in app/http/errors.py stay the caller's), its magic-byte check and its summary."""

from __future__ import annotations

import asyncio
import hashlib
import logging
from collections.abc import Awaitable, Callable, Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from starlette.requests import Request

from ..http.request_body import declared_length, drain, refused_unread
from ..store.content import ContentStore

_WRITE_CHUNK = 1 << 20  # bytes gathered before one write, done off the event loop
HEAD_BYTES = 16  # what the magic-byte checks read


@dataclass(frozen=True)
class Upload:
    path: Path  # temporary file; the caller moves it into the store or deletes it
    id: str  # SHA-256 hex of the bytes
    size: int
    media_type: str


def media_type(
    content_type: str | None,
    accepted: Collection[str],
    unsupported: Callable[[str | None], Exception],
) -> str:
    """The media type without parameters, lower-cased, or `unsupported(content_type)`."""
    media = (content_type or "").split(";", 1)[0].strip().lower()
    if media not in accepted:
        raise unsupported(content_type)
    return media


def _append(path: Path, chunk: bytes) -> None:
    with open(path, "ab") as fh:
        fh.write(chunk)


async def receive(
    request: Request,
    tmp: Path,
    limit: int,
    accepted: Collection[str],
    unsupported: Callable[[str | None], Exception],
    too_large: Callable[[int], Exception],
    check_head: Callable[[str, bytes, int], None],
) -> Upload:
    """The body in `tmp`, or `too_large(limit)` as soon as it passes `limit` (the partial
    file is removed; the rest of the body is not read, the connection is closed after the
    answer). `check_head(media, first bytes, size)` raises when the magic bytes are not
    those of the media type; `tmp` is removed then too."""
    media = media_type(request.headers.get("content-type"), accepted, unsupported)
    declared = declared_length(request)
    if declared is not None and declared > limit:
        raise refused_unread(too_large(limit))  # from the header: no wait for the body
    digest = hashlib.sha256()
    size = 0
    head = b""
    pending: list[bytes] = []
    pending_bytes = 0
    tmp.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_bytes(b"")
    try:
        async for chunk in request.stream():
            size += len(chunk)
            if size > limit:
                tmp.unlink(missing_ok=True)
                await drain(request, size)
                raise too_large(limit)
            digest.update(chunk)
            if len(head) < HEAD_BYTES:
                head += chunk[:HEAD_BYTES]
            pending.append(chunk)
            pending_bytes += len(chunk)
            if pending_bytes >= _WRITE_CHUNK:
                await asyncio.to_thread(_append, tmp, b"".join(pending))
                pending, pending_bytes = [], 0
        if pending:
            await asyncio.to_thread(_append, tmp, b"".join(pending))
        check_head(media, head, size)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return Upload(tmp, digest.hexdigest(), size, media)


async def stored_info(store: ContentStore, item_id: str) -> dict[str, Any] | None:
    if not store.has(item_id):
        return None
    return await asyncio.to_thread(store.info, item_id)


async def store_upload(
    store: ContentStore,
    upload: Upload,
    inspect: Callable[[Path], Awaitable[dict[str, Any]]],
    summarise: Callable[[Upload, dict[str, Any]], dict[str, Any]],
    log: logging.Logger,
    noun: str,
) -> tuple[dict[str, Any], bool]:
    """(summary, created): the stored summary when these bytes are stored already (nothing
    to validate), else `inspect` the file (raising for a bad one), `summarise` it and move
    it into the store. The temporary file is gone afterwards either way."""
    try:
        stored = await stored_info(store, upload.id)
        if stored is not None:
            return stored, False
        fields = await inspect(upload.path)
        info = summarise(upload, fields)
        created = await asyncio.to_thread(store.put, upload.id, upload.path, info)
        if created:
            log.info("stored %s %s (%d bytes)", noun, upload.id[:16], upload.size)
        return info, created
    finally:
        upload.path.unlink(missing_ok=True)  # moved into the store, or not wanted
