"""Read a scene upload: glTF media types, messages and magic-byte check for the shared
upload path in app/uploads/stream.py."""

from __future__ import annotations

from pathlib import Path

from starlette.requests import Request

from renderer.gltf.model import GltfError

from ..uploads.stream import Upload, media_type, receive

GLB_MAGIC = b"glTF"
MEDIA_TYPES = ("model/gltf-binary", "model/gltf+json")


class SceneTooLarge(Exception):
    def __init__(self, limit: int) -> None:
        super().__init__(f"the scene file exceeds the limit of {limit} bytes")


class UnsupportedSceneType(Exception):
    def __init__(self, got: str | None) -> None:
        super().__init__(
            "send a GLB as Content-Type: model/gltf-binary or a self-contained glTF as "
            f"model/gltf+json (got {got or 'none'})"
        )


def scene_media_type(content_type: str | None) -> str:
    return media_type(content_type, MEDIA_TYPES, UnsupportedSceneType)


def _check_head(media: str, head: bytes, size: int) -> None:
    is_glb = head[:4] == GLB_MAGIC
    looks_json = head.lstrip(b" \t\r\n\xef\xbb\xbf")[:1] == b"{"
    if (media == MEDIA_TYPES[0] and not is_glb) or (media == MEDIA_TYPES[1] and not looks_json):
        what = "a GLB (starting with 'glTF')" if media == MEDIA_TYPES[0] else "JSON"
        raise GltfError("body", f"Content-Type {media} but the file is not {what}")


async def receive_upload(request: Request, tmp: Path, limit: int) -> Upload:
    """The body in `tmp` (its id is the SHA-256 hex), or SceneTooLarge as soon as it passes
    `limit`; GltfError when it does not start as its media type says."""
    return await receive(
        request, tmp, limit, MEDIA_TYPES, UnsupportedSceneType, SceneTooLarge, _check_head
    )
