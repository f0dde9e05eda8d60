"""Read an image upload: check its media type, stream it to a temporary file within the byte
limit, hashing as it goes (the id is the SHA-256 hex of the bytes as uploaded)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from starlette.requests import Request

from renderer.images import ImageError
from renderer.images.header import sniff_format

from ..http.request_body import drain

# Media type -> the format its magic bytes must announce.
MEDIA_TYPES = {
    "image/vnd.radiance": "hdr",
    "image/x-exr": "exr",
    "image/png": "png",
}
FORMAT_NAMES = {"hdr": "Radiance .hdr", "exr": "OpenEXR", "png": "PNG"}


class ImageTooLarge(Exception):
    def __init__(self, limit: int) -> None:
        super().__init__(f"the image file exceeds the limit of {limit} bytes")


class UnsupportedImageType(Exception):
    def __init__(self, got: str | None) -> None:
        super().__init__(
            "send a Radiance .hdr as Content-Type: image/vnd.radiance, an OpenEXR as "
            f"image/x-exr or a PNG as image/png (got {got or 'none'})"
        )


@dataclass(frozen=True)
class Upload:
    path: Path  # temporary file; the caller moves it into the store or deletes it
    image_id: str
    size: int
    media_type: str


def image_media_type(content_type: str | None) -> str:
    media = (content_type or "").split(";", 1)[0].strip().lower()
    if media not in MEDIA_TYPES:
        raise UnsupportedImageType(content_type)
    return media


async def receive_image(request: Request, tmp: Path, limit: int) -> Upload:
    """The body in `tmp`, or ImageTooLarge as soon as it passes `limit` (the partial file is
    removed); ImageError when its magic bytes are not those of its media type."""
    media = image_media_type(request.headers.get("content-type"))
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        await drain(request, 0)
        raise ImageTooLarge(limit)
    digest = hashlib.sha256()
    size = 0
    head = b""
    tmp.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(tmp, "wb") as fh:  # chunks are small (64 KiB): buffered writes
            async for chunk in request.stream():
                size += len(chunk)
                if size > limit:
                    raise ImageTooLarge(limit)
                digest.update(chunk)
                if len(head) < 16:
                    head += chunk[:16]
                fh.write(chunk)
    except ImageTooLarge:
        tmp.unlink(missing_ok=True)
        await drain(request, size)
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    found = sniff_format(head)
    if size == 0 or found != MEDIA_TYPES[media]:
        tmp.unlink(missing_ok=True)
        what = FORMAT_NAMES[found] if found else ("empty" if size == 0 else "none we read")
        raise ImageError(
            f"Content-Type {media} but the file is not {FORMAT_NAMES[MEDIA_TYPES[media]]} "
            f"(its magic bytes: {what})"
        )
    return Upload(tmp, digest.hexdigest(), size, media)
