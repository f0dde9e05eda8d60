"""Cube-map conventions: face order, texel-to-direction mapping, seam modes.

This module is the contract that every layout, encoder and test shares. Faces are
ordered +X, -X, +Y, -Y, +Z, -Z and stored top row first, left texel first, as the
OpenGL cube-map table and KTX2 define them.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

# Bump when any output byte for the same request may change.
CONVENTIONS_VERSION = "cubeprobe-conventions/5"  # 2: shadows, 3: sky light, bounces,
# 4: KHR_texture_transform as T * R * S, the glTF spec's complete BRDF, energy compensation,
# 5: KHR_materials_ior, _specular, _clearcoat and _sheen drawn (files using them change), and
#    sky light and bounces read the irradiance volume (skylight/volume.py)

SeamMode = Literal["fov", "none"]
FACE_NAMES: tuple[str, ...] = ("px", "nx", "py", "ny", "pz", "nz")

# Per face: (forward, right, down) world axes. A texel at face coordinates
# (sc, tc) looks along forward + sc*right + tc*down, which reproduces the GL table:
# +X (1,-tc,-sc), -X (-1,-tc,sc), +Y (sc,1,tc), -Y (sc,-1,-tc), +Z (sc,-tc,1), -Z (-sc,-tc,-1).
FACE_BASIS: np.ndarray = np.array(
    [
        [[1, 0, 0], [0, 0, -1], [0, -1, 0]],
        [[-1, 0, 0], [0, 0, 1], [0, -1, 0]],
        [[0, 1, 0], [1, 0, 0], [0, 0, 1]],
        [[0, -1, 0], [1, 0, 0], [0, 0, -1]],
        [[0, 0, 1], [1, 0, 0], [0, -1, 0]],
        [[0, 0, -1], [-1, 0, 0], [0, -1, 0]],
    ],
    dtype=np.float64,
)


def half_tangent(size: int, seam: SeamMode) -> float:
    """tan(fov/2) used to render a face of `size` texels.

    With seam "fov", fov = 2*atan(s/(s-0.5)) with s = size/2, i.e. tan = N/(N-1):
    edge texel centres land exactly on the cube edges.
    """
    if seam == "none":
        return 1.0
    if size < 2:
        raise ValueError("seam 'fov' needs a face of at least 2 texels")
    return size / (size - 1)


def fov_degrees(size: int, seam: SeamMode) -> float:
    return math.degrees(2.0 * math.atan(half_tangent(size, seam)))


def texel_coords(size: int, seam: SeamMode) -> np.ndarray:
    """Face coordinate (sc or tc) of each texel centre along one axis."""
    i = np.arange(size, dtype=np.float64)
    if seam == "none":
        return 2.0 * (i + 0.5) / size - 1.0
    return 2.0 * i / (size - 1) - 1.0


def face_directions(size: int, seam: SeamMode, normalize: bool = True) -> np.ndarray:
    """World direction of every texel centre: array (6, size, size, 3), [face, row, col]."""
    c = texel_coords(size, seam)
    sc = c[None, :, None]  # varies along columns
    tc = c[:, None, None]  # varies along rows
    out = np.empty((6, size, size, 3), dtype=np.float64)
    for f, (fwd, right, down) in enumerate(FACE_BASIS):
        out[f] = fwd + sc * right + tc * down
    if normalize:
        out /= np.linalg.norm(out, axis=-1, keepdims=True)
    return out


def lookup_scale(size: int, seam: SeamMode) -> float:
    """Factor a consumer applies to the two minor components of a lookup vector."""
    return 1.0 if seam == "none" else (size - 1) / size


def level_sizes(size: int, mipmaps: bool) -> list[int]:
    """Edge length of every mip level, largest first, down to 1x1."""
    if not mipmaps:
        return [size]
    sizes = [size]
    while sizes[-1] > 1:
        sizes.append(max(1, sizes[-1] >> 1))
    return sizes


def direction_to_face(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of the table: unit directions (..., 3) -> (face, sc, tc) with sc, tc in [-1, 1]."""
    d = np.asarray(d, dtype=np.float64)
    ax = np.abs(d)
    major = np.argmax(ax, axis=-1)
    comp = np.take_along_axis(d, major[..., None], axis=-1)[..., 0]
    face = major * 2 + (comp < 0)
    basis = FACE_BASIS[face]  # (..., 3, 3)
    ma = np.abs(comp)
    sc = np.einsum("...k,...k->...", d, basis[..., 1, :]) / ma
    tc = np.einsum("...k,...k->...", d, basis[..., 2, :]) / ma
    return face, sc, tc
