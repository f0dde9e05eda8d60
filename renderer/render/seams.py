"""Make the shared edge texels of adjacent faces equal (seam: fov).

With the stretch mapping, border texels of adjacent faces sit on the very same
directions, so replacing each by the mean of its twins (three at a corner) is exact,
not a blur. Rendering alone already makes them equal up to rasterisation precision;
anti-aliasing and filtered mip levels need this step.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..conventions import face_directions
from ..encode.srgb import SRGB8_TO_LINEAR, linear_to_srgb8


@lru_cache(maxsize=32)
def edge_groups(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(face, row, col) of every border texel and the id of the direction it shares."""
    border = np.zeros((size, size), dtype=bool)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    rows, cols = np.nonzero(border)
    dirs = face_directions(size, "fov", normalize=False)[:, rows, cols]  # (6, B, 3)
    # (N-1) * direction is integral on the stretch grid, so keys are exact.
    keys = np.rint(dirs * (size - 1)).astype(np.int64).reshape(-1, 3)
    _, group = np.unique(keys, axis=0, return_inverse=True)
    faces = np.repeat(np.arange(6), len(rows))
    return faces, np.tile(rows, 6), np.tile(cols, 6), group.reshape(-1)


def average_edges(level: np.ndarray) -> np.ndarray:
    """In place on (6, N, N, 4) uint8 sRGB (averaged in linear light) or float linear data."""
    n = level.shape[1]
    if n == 1:
        level[:] = _from_linear(_to_linear(level).mean(axis=0, keepdims=True), level.dtype)
        return level
    faces, rows, cols, group = edge_groups(n)
    values = _to_linear(level[faces, rows, cols])
    sums = np.zeros((group.max() + 1, values.shape[-1]))
    np.add.at(sums, group, values)
    counts = np.bincount(group)[:, None]
    level[faces, rows, cols] = _from_linear((sums / counts)[group], level.dtype)
    return level


def _to_linear(values: np.ndarray) -> np.ndarray:
    if values.dtype == np.uint8:
        out = SRGB8_TO_LINEAR[values]
        out[..., 3] = values[..., 3] / 255.0  # alpha is linear
        return out
    return values.astype(np.float64)


def _from_linear(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    if dtype == np.uint8:
        out = linear_to_srgb8(values)
        out[..., 3] = np.rint(np.clip(values[..., 3], 0, 1) * 255.0).astype(np.uint8)
        return out
    return values.astype(dtype)
