"""Arrangements of the six cube faces into one image (crosses, strips, equirect) or a ZIP.

Input everywhere is `faces`, an array (6, N, N, C) in the order and orientation of
`conventions` (+X, -X, +Y, -Y, +Z, -Z, top row first); C is 4 (sRGB RGBA8) for real output.
The tile layouts copy texels only, so they accept any dtype and channel count (tests feed
them direction vectors). Empty cells are zero, i.e. transparent black for RGBA.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable

import numpy as np

from ..conventions import FACE_NAMES, SeamMode, direction_to_face
from .png_encode import encode_png
from .srgb import SRGB8_TO_LINEAR, linear_to_srgb8

PX, NX, PY, NY, PZ, NZ = range(6)

# Tile placements: face -> (cell row, cell column, rotated by 180 degrees), plus grid size.
# In the horizontal cross every neighbour across a tile edge is the adjacent cube face
# (e.g. +Z's right column is +X's left column), which is why no tile needs rotating.
CROSS_H_GRID = (3, 4)
CROSS_H_CELLS: dict[int, tuple[int, int, bool]] = {
    PY: (0, 1, False),
    NX: (1, 0, False),
    PZ: (1, 1, False),
    PX: (1, 2, False),
    NZ: (1, 3, False),
    NY: (2, 1, False),
}
# In the vertical cross -Z hangs below -Y; turning it by 180 degrees makes its bottom row
# (which borders -Y's bottom row on the cube) its top row, so that cube edge stays continuous.
CROSS_V_GRID = (4, 3)
CROSS_V_CELLS: dict[int, tuple[int, int, bool]] = {
    PY: (0, 1, False),
    NX: (1, 0, False),
    PZ: (1, 1, False),
    PX: (1, 2, False),
    NY: (2, 1, False),
    NZ: (3, 1, True),
}
STRIP_H_GRID = (1, 6)
STRIP_H_CELLS: dict[int, tuple[int, int, bool]] = {f: (0, f, False) for f in range(6)}
STRIP_V_GRID = (6, 1)
STRIP_V_CELLS: dict[int, tuple[int, int, bool]] = {f: (f, 0, False) for f in range(6)}

# Rows per equirect band are chosen so a band holds about this many pixels: the temporaries
# (directions, indices, four taps in float) then stay around 100 MB even for 4096x2048.
_EQUIRECT_BAND_PIXELS = 1 << 18


def _check_faces(faces: np.ndarray) -> int:
    if faces.ndim != 4 or faces.shape[0] != 6 or faces.shape[1] != faces.shape[2]:
        raise ValueError(f"expected faces of shape (6, N, N, C), got {faces.shape}")
    if faces.shape[1] < 1:
        raise ValueError("faces must be at least 1x1")
    return int(faces.shape[1])


def _assemble(
    faces: np.ndarray, grid: tuple[int, int], cells: dict[int, tuple[int, int, bool]]
) -> np.ndarray:
    n = _check_faces(faces)
    rows, cols = grid
    out = np.zeros((rows * n, cols * n, *faces.shape[3:]), dtype=faces.dtype)
    for f, (r, c, rot) in cells.items():
        out[r * n : (r + 1) * n, c * n : (c + 1) * n] = faces[f, ::-1, ::-1] if rot else faces[f]
    return out


def _disassemble(
    img: np.ndarray, grid: tuple[int, int], cells: dict[int, tuple[int, int, bool]]
) -> np.ndarray:
    rows, cols = grid
    if img.ndim < 2 or img.shape[0] % rows or img.shape[1] % cols:
        raise ValueError(f"image of shape {img.shape} is not a {cols}x{rows} grid of tiles")
    n = img.shape[0] // rows
    if img.shape[1] // cols != n or n < 1:
        raise ValueError(f"image of shape {img.shape} does not hold square {cols}x{rows} tiles")
    faces = np.empty((6, n, n, *img.shape[2:]), dtype=img.dtype)
    for f, (r, c, rot) in cells.items():
        tile = img[r * n : (r + 1) * n, c * n : (c + 1) * n]
        faces[f] = tile[::-1, ::-1] if rot else tile
    return faces


def cross_horizontal(faces: np.ndarray) -> np.ndarray:
    """4N wide, 3N high: middle row -X, +Z, +X, -Z; +Y above and -Y below +Z."""
    return _assemble(faces, CROSS_H_GRID, CROSS_H_CELLS)


def cross_vertical(faces: np.ndarray) -> np.ndarray:
    """3N wide, 4N high: +Y; -X, +Z, +X; -Y; -Z rotated by 180 degrees (centre column)."""
    return _assemble(faces, CROSS_V_GRID, CROSS_V_CELLS)


def strip_horizontal(faces: np.ndarray) -> np.ndarray:
    """6N wide, N high, faces left to right in face order."""
    return _assemble(faces, STRIP_H_GRID, STRIP_H_CELLS)


def strip_vertical(faces: np.ndarray) -> np.ndarray:
    """N wide, 6N high, faces top to bottom in face order."""
    return _assemble(faces, STRIP_V_GRID, STRIP_V_CELLS)


def faces_from_cross_horizontal(img: np.ndarray) -> np.ndarray:
    return _disassemble(img, CROSS_H_GRID, CROSS_H_CELLS)


def faces_from_cross_vertical(img: np.ndarray) -> np.ndarray:
    """Inverse of `cross_vertical`, turning -Z back upright."""
    return _disassemble(img, CROSS_V_GRID, CROSS_V_CELLS)


def faces_from_strip_horizontal(img: np.ndarray) -> np.ndarray:
    return _disassemble(img, STRIP_H_GRID, STRIP_H_CELLS)


def faces_from_strip_vertical(img: np.ndarray) -> np.ndarray:
    return _disassemble(img, STRIP_V_GRID, STRIP_V_CELLS)


def equirect_directions(width: int, height: int, rows: slice | None = None) -> np.ndarray:
    """Unit view direction of each pixel centre of a width x height equirect, (H, W, 3).

    Longitude phi = 2*pi*(c+0.5)/W - pi, latitude theta = pi/2 - pi*(r+0.5)/H, direction
    (cos theta sin phi, sin theta, -cos theta cos phi): the centre looks toward -Z, +X is to
    its right, the top row looks up. `rows` restricts the result to a band of rows.
    """
    r = np.arange(height, dtype=np.float64)[rows if rows is not None else slice(None)]
    c = np.arange(width, dtype=np.float64)
    phi = 2.0 * np.pi * (c + 0.5) / width - np.pi
    theta = np.pi / 2 - np.pi * (r + 0.5) / height
    ct, st = np.cos(theta)[:, None], np.sin(theta)[:, None]
    out = np.empty((len(r), width, 3), dtype=np.float64)
    out[..., 0] = ct * np.sin(phi)
    out[..., 1] = st
    out[..., 2] = -ct * np.cos(phi)
    return out


def _texel_position(s: np.ndarray, n: int, seam: SeamMode) -> np.ndarray:
    """Face coordinate in [-1, 1] -> continuous texel index, clamped to the outer centres."""
    if seam == "fov":
        x = (s + 1.0) * ((n - 1) / 2.0)  # edge texel centres lie on the cube edge: exact
    elif seam == "none":
        x = (s + 1.0) * (n / 2.0) - 0.5
    else:
        raise ValueError(f"unknown seam mode {seam!r}")
    return np.clip(x, 0.0, n - 1.0)


def sample_faces(faces: np.ndarray, directions: np.ndarray, seam: SeamMode) -> np.ndarray:
    """Bilinear lookup of RGBA8 sRGB faces along unit `directions` (..., 3) -> (..., 4) uint8.

    Colour is interpolated in linear light and re-encoded exactly; alpha linearly. Each
    lookup stays within the face the direction hits (no filtering across cube edges).
    """
    n = _check_faces(faces)
    if faces.dtype != np.uint8 or faces.shape[3] != 4:
        raise ValueError("faces must be (6, N, N, 4) uint8")
    if seam == "fov" and n < 2:
        raise ValueError("seam 'fov' needs faces of at least 2 texels")
    shape = directions.shape[:-1]
    face, sc, tc = direction_to_face(directions.reshape(-1, 3))
    x = _texel_position(sc, n, seam)
    y = _texel_position(tc, n, seam)
    # Left/top tap clamped so the right/bottom tap stays inside; fx, fy then reach 1 exactly.
    x0 = np.minimum(np.floor(x), max(n - 2, 0)).astype(np.intp)
    y0 = np.minimum(np.floor(y), max(n - 2, 0)).astype(np.intp)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    step = 1 if n > 1 else 0
    base = face.astype(np.intp) * (n * n) + y0 * n + x0
    # Gather whole RGBA texels as uint32 words: one fancy-index per tap instead of four.
    words = np.ascontiguousarray(faces).view(np.uint32).reshape(-1)

    def tap(offset: int) -> np.ndarray:
        texel = words[base + offset].view(np.uint8).reshape(-1, 4)
        out = np.empty(texel.shape, dtype=np.float64)
        out[:, :3] = SRGB8_TO_LINEAR[texel[:, :3]]
        out[:, 3] = texel[:, 3]
        return out

    top = tap(0) * (1.0 - fx) + tap(step) * fx
    bottom = tap(step * n) * (1.0 - fx) + tap(step * n + step) * fx
    mixed = top * (1.0 - fy) + bottom * fy
    result = np.empty((mixed.shape[0], 4), dtype=np.uint8)
    result[:, :3] = linear_to_srgb8(mixed[:, :3])
    result[:, 3] = np.floor(np.clip(mixed[:, 3], 0.0, 255.0) + 0.5).astype(np.uint8)
    return result.reshape(*shape, 4)


def equirect(faces: np.ndarray, seam: SeamMode) -> np.ndarray:
    """2N x N longitude/latitude image resampled bilinearly (in linear light) from the faces."""
    n = _check_faces(faces)
    height, width = n, 2 * n
    out = np.empty((height, width, 4), dtype=np.uint8)
    band = max(1, _EQUIRECT_BAND_PIXELS // width)
    for r0 in range(0, height, band):
        rows = slice(r0, min(height, r0 + band))
        out[rows] = sample_faces(faces, equirect_directions(width, height, rows), seam)
    return out


_IMAGE_LAYOUTS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "cross-horizontal": cross_horizontal,
    "cross-vertical": cross_vertical,
    "strip-horizontal": strip_horizontal,
    "strip-vertical": strip_vertical,
}


def arrange(faces: np.ndarray, layout: str, seam: SeamMode) -> np.ndarray:
    """The image for a request layout ("cross-horizontal", ..., "equirect"; "_" also accepted).

    `seam` matters only for "equirect". "faces" is not an image: use `faces_zip`.
    """
    key = layout.replace("_", "-")
    if key == "equirect":
        return equirect(faces, seam)
    if key in _IMAGE_LAYOUTS:
        return _IMAGE_LAYOUTS[key](faces)
    if key == "faces":
        raise ValueError("layout 'faces' is a ZIP of six PNGs: use faces_zip()")
    raise ValueError(f"unknown layout {layout!r}")


# Fixed metadata so the archive bytes depend only on the faces (1980-01-01 is ZIP's epoch).
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def faces_zip(faces: np.ndarray) -> bytes:
    """ZIP of px.png, nx.png, py.png, ny.png, pz.png, nz.png (stored: PNG is already deflated)."""
    _check_faces(faces)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for name, face in zip(FACE_NAMES, faces, strict=True):
            info = zipfile.ZipInfo(f"{name}.png", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_STORED
            info.create_system = 3  # Unix; the default depends on the host OS
            info.external_attr = 0o100644 << 16  # regular file, rw-r--r--
            zf.writestr(info, encode_png(face))
    return buf.getvalue()
