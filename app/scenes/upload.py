"""Read an upload: check its media type, stream it to a temporary file within the byte limit,
hashing as it goes (the id is the SHA-256 hex of the bytes as uploaded)."""

from __future__ import annotations

import asyncio
import hashlib
from dataclasses import dataclass
from pathlib import Path

from starlette.requests import Request

from renderer.gltf.model import GltfError

from ..http.request_body import drain
from .store import MEDIA_TYPES

_WRITE_CHUNK = 1 << 20  # bytes gathered before one write, done off the event loop
GLB_MAGIC = b"glTF"


class SceneTooLarge(Exception):
    def __init__(self, limit: int) -> None:
        super().__init__(f"the scene file exceeds the limit of {limit} bytes")


class UnsupportedSceneType(Exception):
    def __init__(self, got: str | None) -> None:
        super().__init__(
            "send a GLB as Content-Type: model/gltf-binary or a self-contained glTF as "
            f"model/gltf+json (got {got or 'none'})"
        )


@dataclass(frozen=True)
class Upload:
    path: Path  # temporary file; the caller moves it into the store or deletes it
    scene_id: str
    size: int
    media_type: str


def scene_media_type(content_type: str | None) -> str:
    media = (content_type or "").split(";", 1)[0].strip().lower()
    if media not in MEDIA_TYPES:
        raise UnsupportedSceneType(content_type)
    return media


def _append(path: Path, chunk: bytes) -> None:
    with open(path, "ab") as fh:
        fh.write(chunk)


async def receive_upload(request: Request, tmp: Path, limit: int) -> Upload:
    """The body in `tmp`, or SceneTooLarge as soon as it passes `limit` (the partial file is
    removed; the rest of the body is not read, the connection is closed after the answer)."""
    media = scene_media_type(request.headers.get("content-type"))
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        await drain(request, 0)
        raise SceneTooLarge(limit)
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
                raise SceneTooLarge(limit)
            digest.update(chunk)
            if len(head) < 16:
                head += chunk[:16]
            pending.append(chunk)
            pending_bytes += len(chunk)
            if pending_bytes >= _WRITE_CHUNK:
                await asyncio.to_thread(_append, tmp, b"".join(pending))
                pending, pending_bytes = [], 0
        if pending:
            await asyncio.to_thread(_append, tmp, b"".join(pending))
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    is_glb = head[:4] == GLB_MAGIC
    looks_json = head.lstrip(b" \t\r\n\xef\xbb\xbf")[:1] == b"{"
    if (media == MEDIA_TYPES[0] and not is_glb) or (media == MEDIA_TYPES[1] and not looks_json):
        tmp.unlink(missing_ok=True)
        what = "a GLB (starting with 'glTF')" if media == MEDIA_TYPES[0] else "JSON"
        raise GltfError("body", f"Content-Type {media} but the file is not {what}")
    return Upload(tmp, digest.hexdigest(), size, media)
