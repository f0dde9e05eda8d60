"""ASTC 4x4 LDR sRGB block compression (pixel "astc-4x4", KTX2 only) for mobile GPUs.

The blocks come from `astc-encoder-py` (Python bindings of Arm's astcenc); no block coder
is written here. Quality preset "fast" (10): on a 256 gradient 13 ms a face for 50.9 dB,
against 159 ms for 59.8 dB at "medium", and 263 ms for 61.9 dB with ispc-texcomp's ASTC
coder ("fast"): the encode must stay under the render time (docs/bench.md). HDR is not
offered: no independent decoder of ASTC HDR is packaged, and Chromium's WebGL exposes the
"ldr" profile only, so its output could not be checked.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from astc_encoder import ASTCConfig, ASTCContext, ASTCImage, ASTCProfile, ASTCSwizzle, ASTCType

QUALITY: Final = 10.0  # ASTCQualityPreset.FAST


def context() -> ASTCContext:
    """A new astcenc context: one per level, since a context compresses one image at a time."""
    return ASTCContext(ASTCConfig(ASTCProfile.LDR_SRGB, 4, 4, 1, QUALITY), 1)


def compress_face_astc(face: np.ndarray, ctx: ASTCContext) -> bytes:
    """One (m, m, 4) uint8 sRGB face, m a multiple of 4, as ASTC 4x4 blocks in row order."""
    m = face.shape[0]
    image = ASTCImage(ASTCType.U8, m, m, 1, np.ascontiguousarray(face, np.uint8).tobytes())
    return bytes(ctx.compress(image, ASTCSwizzle()))
