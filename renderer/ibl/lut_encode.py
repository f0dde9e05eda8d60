"""The BRDF LUT as a file: 16-bit PNG (R = A, G = B, blue 0) or a 2D KTX2 R16G16_SFLOAT.

pypng writes the 16-bit PNG (Pillow cannot write 16-bit RGB). The KTX2 follows the same
specification as renderer/encode/ktx2.py (which writes cube maps only), reusing its header,
level index and key/value helpers: one face, one level, a two-sample float DFD.
"""

from __future__ import annotations

import io
import json
import struct

import numpy as np
import png

from ..encode import ktx2

VK_R16G16_SFLOAT = 83
LUT_KEY = "cubeprobe.brdfLut"


def lut_info(size: int) -> str:
    return json.dumps(
        {
            "rows": "row j (top first): roughness = (j + 0.5) / size, alpha = roughness^2",
            "columns": "column i: NdotV = (i + 0.5) / size",
            "channels": "R = A, G = B: specular = F0 * A + B",
            "brdf": "GGX, height-correlated Smith visibility, Schlick Fresnel",
            "size": size,
        },
        sort_keys=True,
        separators=(",", ":"),
    )


def lut_png(lut: np.ndarray) -> bytes:
    """(S, S, 2) in [0, 1] -> 16-bit RGB PNG, row 0 first."""
    size = lut.shape[0]
    rgb = np.zeros((size, size, 3), dtype=np.uint16)
    rgb[..., :2] = np.rint(np.clip(lut, 0.0, 1.0) * 65535.0).astype(np.uint16)
    out = io.BytesIO()
    writer = png.Writer(size, size, greyscale=False, alpha=False, bitdepth=16)
    writer.write(out, rgb.reshape(size, size * 3).tolist())
    return out.getvalue()


def _dfd_rg16f() -> bytes:
    samples = b""
    for i, channel in enumerate((0, 1)):  # red, green
        samples += struct.pack(
            "<HBB4BII", i * 16, 15, channel | 0x80 | 0x40, 0, 0, 0, 0, 0xBF800000, 0x3F800000
        )
    block_size = 24 + len(samples)
    head = struct.pack(
        "<IHH4B4B8B", 0, 2, block_size, 1, 1, 1, 0, 0, 0, 0, 0, 4, *(0,) * 7
    )  # KHR basic, RGBSDA, BT.709, linear, 1x1x1x1 blocks, 4 bytes per texel
    return struct.pack("<I", 4 + block_size) + head + samples


def lut_ktx2(lut: np.ndarray) -> bytes:
    size = lut.shape[0]
    data = np.ascontiguousarray(lut, dtype="<f2").tobytes()
    dfd = _dfd_rg16f()
    kvd = ktx2._kvd(
        {
            "KTXorientation": b"rd\0",
            "KTXwriter": ktx2._writer().encode() + b"\0",
            LUT_KEY: lut_info(size).encode() + b"\0",
        }
    )
    dfd_offset = ktx2._HEADER.size + ktx2._LEVEL.size
    kvd_offset = dfd_offset + len(dfd)
    start = ktx2._align(kvd_offset + len(kvd), 4)
    header = ktx2._HEADER.pack(
        ktx2.IDENTIFIER, VK_R16G16_SFLOAT, 2, size, size, 0, 0, 1, 1, 0,
        dfd_offset, len(dfd), kvd_offset, len(kvd), 0, 0,
    )  # fmt: skip
    index = ktx2._LEVEL.pack(start, len(data), len(data))
    body = header + index + dfd + kvd
    return body + b"\0" * (start - len(body)) + data
