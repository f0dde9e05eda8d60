"""Which of our layouts an image is, from its dimensions alone (the ratios are distinct),
and its pixels turned into what the sky pass samples.

equirect 2:1 (the README's mapping for our own equirect output), cross-horizontal 4:3,
cross-vertical 3:4, strip-horizontal 6:1, strip-vertical 1:6, with the tile placements of
renderer/encode/layouts.py, whose inverses un-layout them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..encode import layouts
from .header import ImageError

ImageLayout = str  # "equirect" or one of CUBE_LAYOUTS

# layout -> (tiles across, tiles down, inverse of our own arrangement)
CUBE_LAYOUTS: dict[str, tuple[int, int, Callable[[np.ndarray], np.ndarray]]] = {
    "cross-horizontal": (4, 3, layouts.faces_from_cross_horizontal),
    "cross-vertical": (3, 4, layouts.faces_from_cross_vertical),
    "strip-horizontal": (6, 1, layouts.faces_from_strip_horizontal),
    "strip-vertical": (1, 6, layouts.faces_from_strip_vertical),
}
MIN_FACE = 2  # a seam 'fov' face needs two texels
MIN_EQUIRECT_HEIGHT = 2


def detect_layout(width: int, height: int) -> tuple[ImageLayout, int]:
    """(layout, face size or equirect height) for an image of these dimensions."""
    if width == 2 * height:
        if height < MIN_EQUIRECT_HEIGHT:
            raise ImageError(f"an equirect image needs at least 4x2 pixels, not {width}x{height}")
        return "equirect", height
    for name, (across, down, _) in CUBE_LAYOUTS.items():
        if width * down == height * across and width % across == 0:
            n = width // across
            if n < MIN_FACE:
                raise ImageError(f"{name} faces of {n} pixel: at least {MIN_FACE} are needed")
            return name, n
    raise ImageError(
        f"{width}x{height} matches no layout: equirect is 2:1, cross-horizontal 4:3, "
        "cross-vertical 3:4, strip-horizontal 6:1, strip-vertical 1:6 (square faces)"
    )


def unlayout(pixels: np.ndarray, layout: ImageLayout) -> np.ndarray:
    """An equirect as it is (H, 2H, 3); a cube layout as its faces (6, N, N, 3)."""
    if layout == "equirect":
        return pixels
    return np.ascontiguousarray(CUBE_LAYOUTS[layout][2](pixels))
