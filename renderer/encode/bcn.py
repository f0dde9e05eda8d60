"""BC6H and BC7 block compression of cube-map levels, for the KTX2 and DDS writers (and the
dispatch to ASTC 4x4, renderer/encode/astc.py, for KTX2).

The blocks come from `ispc-texcomp` (Python bindings of Intel's ISPC Texture Compressor);
no block coder is written here. Chosen over etcpak (BC7 only, no BC6H): one package for
both formats, with BC7 at about 47 dB on a smooth gradient at its "basic" profile.

A level whose edge is not a multiple of 4 (2x2 and 1x1 mip levels; faces of other sizes)
is padded to whole 4x4 blocks by replicating its last row and column, as BCn requires;
the container keeps the level's logical size, so readers crop the padding away.
"""

from __future__ import annotations

from typing import Final, Literal

import ispc_texcomp
import numpy as np
from astc_encoder import ASTCContext

from renderer.encode.astc import compress_face_astc, context

BlockPixel = Literal["bc7", "bc6h", "astc-4x4"]
BLOCK_BYTES = 16  # every format here: 128 bits per 4x4 block
# The uncompressed texels each format is encoded from (what the renderer is asked for).
SOURCE_PIXEL: dict[str, Literal["rgba8", "rgba16f"]] = {
    "bc7": "rgba8",
    "bc6h": "rgba16f",
    "astc-4x4": "rgba8",
}
# Profiles by level edge. From QUICK_FROM texels up (where the time goes: at N = 256 the
# levels 256 and 128 are 94% of the texels) the quickest ones: on 256 probes (direction sky,
# lit example) BC7 "ultrafast" is 20 to 35x quicker than "fast" for 0.2 to 2.3 dB less (still
# above 52 dB), BC6H "veryfast" 5x quicker for 0.6 dB less. Smaller levels keep "fast":
# there "ultrafast" costs 5 dB on the sky at 32 (39.8 against 45.6) and the small levels are
# cheap. "basic" gained at most 1.5 dB over "fast", "slow" nothing (docs/bench.md).
QUICK_FROM: Final = 128


def bc7_profile(m: int) -> Literal["ultrafast", "fast"]:
    return "ultrafast" if m >= QUICK_FROM else "fast"


def bc6h_profile(m: int) -> Literal["veryfast", "fast"]:
    return "veryfast" if m >= QUICK_FROM else "fast"


def is_block_compressed(pixel: str) -> bool:
    return pixel in SOURCE_PIXEL


def blocks_across(n: int) -> int:
    """Blocks along one edge of an n-texel level (at least one)."""
    return max(1, -(-n // 4))


def level_bytes(n: int) -> int:
    """Bytes of one face of an n x n level."""
    return blocks_across(n) ** 2 * BLOCK_BYTES


def _pad(face: np.ndarray) -> np.ndarray:
    n = face.shape[0]
    m = 4 * blocks_across(n)
    if m == n:
        return face
    return np.pad(face, ((0, m - n), (0, m - n), (0, 0)), mode="edge")


def compress_face(face: np.ndarray, pixel: BlockPixel, astc: ASTCContext | None = None) -> bytes:
    """One (n, n, 4) face, uint8 sRGB (bc7, astc-4x4) or float16 linear (bc6h), as blocks in
    row order of blocks, top first. `astc`: the level's astcenc context."""
    m = 4 * blocks_across(face.shape[0])
    if pixel == "astc-4x4":
        data = compress_face_astc(_pad(np.asarray(face, np.uint8)), astc or context())
    elif pixel == "bc7":
        src = np.ascontiguousarray(_pad(np.asarray(face, np.uint8)))
        m = src.shape[0]
        surface = ispc_texcomp.RGBASurface(src.tobytes(), m, m, m * 4)
        settings = ispc_texcomp.BC7EncSettings.from_profile(bc7_profile(m))
        data = ispc_texcomp.compress_blocks_bc7(surface, settings)
    else:
        # Unsigned format: negative values (and NaN) become 0, infinities the largest half.
        # In half floats throughout: the renderer's texels already are (no float32 copy).
        half = np.nan_to_num(np.asarray(face, "<f2"), nan=0.0, posinf=65504.0)
        src = np.ascontiguousarray(_pad(np.clip(half, 0.0, 65504.0, dtype="<f2")))
        m = src.shape[0]
        surface = ispc_texcomp.RGBASurface(src.tobytes(), m, m, m * 8)  # RGBA half floats
        settings6 = ispc_texcomp.BC6HEncSettings.from_profile(bc6h_profile(m))
        data = ispc_texcomp.compress_blocks_bc6h(surface, settings6)
    if len(data) != level_bytes(face.shape[0]):
        raise RuntimeError(f"{pixel} encoder returned {len(data)} bytes for a {m}px face")
    return bytes(data)


def compress_level(level: np.ndarray, pixel: BlockPixel) -> list[bytes]:
    """The six faces of a (6, n, n, 4) level, each as blocks."""
    ctx = context() if pixel == "astc-4x4" else None
    return [compress_face(level[f], pixel, ctx) for f in range(6)]
