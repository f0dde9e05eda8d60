"""Read an image upload: image media types, messages and magic-byte check for the shared
upload path in app/uploads/stream.py."""

from __future__ import annotations

from pathlib import Path

from starlette.requests import Request

from renderer.images import ImageError
from renderer.images.header import sniff_format

from ..uploads.stream import Upload, media_type, receive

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


def image_media_type(content_type: str | None) -> str:
    return media_type(content_type, MEDIA_TYPES, UnsupportedImageType)


def _check_head(media: str, head: bytes, size: int) -> None:
    found = sniff_format(head)
    if size == 0 or found != MEDIA_TYPES[media]:
        what = FORMAT_NAMES[found] if found else ("empty" if size == 0 else "none we read")
        raise ImageError(
            f"Content-Type {media} but the file is not {FORMAT_NAMES[MEDIA_TYPES[media]]} "
            f"(its magic bytes: {what})"
        )


async def receive_image(request: Request, tmp: Path, limit: int) -> Upload:
    """The body in `tmp` (its id is the SHA-256 hex), or ImageTooLarge as soon as it passes
    `limit`; ImageError when its magic bytes are not those of its media type."""
    return await receive(
        request, tmp, limit, MEDIA_TYPES, UnsupportedImageType, ImageTooLarge, _check_head
    )
