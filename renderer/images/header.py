"""Image headers read before any pixel is decoded, so that a file lying about huge
dimensions is refused without allocating them.

PNG: the IHDR chunk (RFC 2083). Radiance .hdr: the text header up to the blank line and the
resolution line `-Y H +X W` (the only orientation writers use). OpenEXR: the header read by
the OpenEXR package itself (`header_only=True`).
"""

from __future__ import annotations

import io
import re
import struct
from dataclasses import dataclass
from typing import Literal

ImageFormat = Literal["hdr", "exr", "png"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EXR_MAGIC = b"v/1\x01"
RADIANCE_MAGICS = (b"#?RADIANCE", b"#?RGBE")
_RADIANCE_HEADER_MAX = 64 * 1024  # bytes of text before the resolution line
_RESOLUTION = re.compile(rb"-Y (\d{1,9}) \+X (\d{1,9})")
# PNG colour types -> channels: grey, RGB, palette, grey+alpha, RGBA.
_PNG_CHANNELS = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}


class ImageError(ValueError):
    """The file is not an image we read, or its header is wrong; `field` names where."""

    def __init__(self, message: str, field: str = "body") -> None:
        super().__init__(message)
        self.field = field
        self.message = message


@dataclass(frozen=True)
class ImageHeader:
    format: ImageFormat
    width: int
    height: int
    channels: int
    bit_depth: int  # bits per channel as stored (RGBE: 8; EXR: 16 or 32)

    @property
    def pixels(self) -> int:
        return self.width * self.height


def sniff_format(head: bytes) -> ImageFormat | None:
    """The format its first bytes announce, or None."""
    if head.startswith(PNG_SIGNATURE):
        return "png"
    if head.startswith(EXR_MAGIC):
        return "exr"
    if head.startswith(RADIANCE_MAGICS):
        return "hdr"
    return None


def probe_header(data: bytes) -> ImageHeader:
    """The header of `data`; ImageError when it is none of PNG, OpenEXR, Radiance."""
    fmt = sniff_format(data[:16])
    if fmt is None:
        raise ImageError(
            "not a Radiance .hdr (#?RADIANCE), OpenEXR (v/1\\x01) or PNG file: wrong magic bytes"
        )
    header = {"png": _png, "hdr": _radiance, "exr": _exr}[fmt](data)
    if header.width < 1 or header.height < 1:
        raise ImageError(f"the header gives {header.width}x{header.height} pixels")
    return header


def _png(data: bytes) -> ImageHeader:
    if len(data) < 33 or data[12:16] != b"IHDR":
        raise ImageError("PNG without an IHDR chunk (truncated?)")
    width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
    if colour not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16):
        raise ImageError(f"PNG colour type {colour} with bit depth {depth} is not valid")
    if depth != 8 and depth != 16:
        raise ImageError(f"PNG bit depth {depth}: only 8- and 16-bit images are read")
    return ImageHeader("png", width, height, _PNG_CHANNELS[colour], depth)


def _radiance(data: bytes) -> ImageHeader:
    end = data.find(b"\n\n", 0, _RADIANCE_HEADER_MAX)
    if end < 0:
        raise ImageError("Radiance header without the blank line that ends it (truncated?)")
    lines = data[:end].split(b"\n")
    for line in lines:
        if line.startswith(b"FORMAT=") and line.strip() != b"FORMAT=32-bit_rle_rgbe":
            raise ImageError(f"Radiance {line.decode('latin-1')!s}: only 32-bit_rle_rgbe is read")
    line_end = data.find(b"\n", end + 2, end + 2 + 64)
    match = _RESOLUTION.fullmatch(data[end + 2 : line_end if line_end >= 0 else end + 2 + 64])
    if match is None:
        raise ImageError("Radiance resolution line is not '-Y <height> +X <width>'")
    return ImageHeader("hdr", int(match.group(2)), int(match.group(1)), 3, 8)


def _exr(data: bytes) -> ImageHeader:
    import OpenEXR

    try:
        with OpenEXR.File(io.BytesIO(data), header_only=True) as f:
            # Read inside the block: the dict the binding hands out is emptied on close.
            (x0, y0), (x1, y1) = (tuple(int(v) for v in c) for c in f.header()["dataWindow"])
            names = {getattr(c, "name", str(c)) for c in f.header().get("channels") or []}
    except Exception as exc:  # the reader's own message says what is wrong
        raise ImageError(f"OpenEXR header unreadable: {exc}") from None
    if not ({"R", "G", "B"} <= names or "Y" in names):
        raise ImageError(f"OpenEXR channels {sorted(names)}: need R, G and B (or Y)")
    return ImageHeader("exr", x1 - x0 + 1, y1 - y0 + 1, 4 if "A" in names else 3, 32)
