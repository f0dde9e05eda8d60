"""An uploaded image as an environment: header checked against the limits, then decoded."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .decode import decode_pixels
from .header import ImageError, ImageHeader, probe_header
from .layout import ImageLayout, detect_layout, unlayout

MAX_SIDE = 16384  # GL_MAX_TEXTURE_SIZE of llvmpipe: the widest texture the sky pass gets


@dataclass(frozen=True)
class ImageLimits:
    max_pixels: int = 8192 * 4096
    max_side: int = MAX_SIDE


@dataclass(frozen=True)
class Environment:
    header: ImageHeader
    layout: ImageLayout
    pixels: np.ndarray  # linear float32: equirect (H, 2H, 3), cube faces (6, N, N, 3)

    @property
    def nbytes(self) -> int:
        return int(self.pixels.nbytes)


def check_header(header: ImageHeader, limits: ImageLimits) -> ImageLayout:
    """The layout; ImageError when the dimensions pass a limit or match no layout."""
    if header.pixels > limits.max_pixels:
        raise ImageError(
            f"{header.width}x{header.height} = {header.pixels} pixels, at most "
            f"{limits.max_pixels} (CUBEPROBE_MAX_IMAGE_PIXELS)"
        )
    if max(header.width, header.height) > limits.max_side:
        raise ImageError(
            f"{header.width}x{header.height}: each side must be at most {limits.max_side}"
        )
    return detect_layout(header.width, header.height)[0]


def read_environment(data: bytes, limits: ImageLimits | None = None) -> Environment:
    """Probe, check, decode and un-layout `data`; ImageError naming what is wrong."""
    header = probe_header(data)
    layout = check_header(header, limits or ImageLimits())
    return Environment(header, layout, unlayout(decode_pixels(data, header), layout))


__all__ = ["Environment", "ImageError", "ImageLimits", "check_header", "read_environment"]
