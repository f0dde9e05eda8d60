"""KTX 2.0 cube-map writer (and a small reader for tests).

Written by hand with `struct` because no maintained pure-Python KTX2 writer exists: the
libktx bindings (`pyktx`) ship only as a source package that needs libktx built from C
sources, and the other PyPI names are readers or Basis Universal wrappers. The byte layout
follows the KTX 2.0 specification, Document Revision 4, and the Khronos Data Format
Specification 1.4 it references.

File produced
-------------
- vkFormat 43 (R8G8B8A8_SRGB, sRGB-encoded uint8), 97 (R16G16B16A16_SFLOAT, linear),
  146 (BC7_SRGB_BLOCK), 143 (BC6H_UFLOAT_BLOCK) or 158 (ASTC_4x4_SRGB_BLOCK; blocks from
  renderer.encode.bcn),
  faceCount 6, layerCount 0, pixelDepth 0, levelCount = number of levels given.
- Faces +X, -X, +Y, -Y, +Z, -Z, rows top first, exactly as given: that is KTX2's
  orientation "rd", which we also write explicitly as `KTXorientation` so that no
  reader has to rely on the default.
- supercompressionScheme 0 (levels padded to lcm(texel or block size, 4)) or 2 (one Zstandard
  frame per level, packed tightly, as the spec requires alignment 1).
- The DFD keeps bytesPlane0 = texel size even when zstd-compressed: revision 4 of the
  spec requires supercompressed files to preserve the pre-deflation bytesPlane values
  (earlier revisions required 0; readers handle both).

Key/value data (sorted by key bytes)
------------------------------------
- `KTXorientation` = "rd"
- `KTXwriter` = "cubeprobe <package version>"
- `cubeprobe.seam` = NUL-terminated compact JSON, for example::

      {"conventions":"cubeprobe-conventions/2","lookupScale":"(N_L-1)/N_L","mode":"fov"}

  `mode` is the seam mode the faces were rendered with. With "fov", edge texel centres
  lie on the cube edges, so a consumer sampling level L (edge N_L texels) must multiply
  the two minor components of its lookup vector (all but the largest-magnitude one) by
  (N_L-1)/N_L, see `renderer.conventions.lookup_scale`. With "none", `lookupScale` is
  "1": sample as usual. `conventions` is CONVENTIONS_VERSION.
"""

from __future__ import annotations

import json
import math
import struct
from importlib import metadata
from typing import Any, Literal

import numpy as np
import zstandard

from renderer.conventions import CONVENTIONS_VERSION
from renderer.encode.bcn import BLOCK_BYTES, SOURCE_PIXEL, compress_level, is_block_compressed

Pixel = Literal["rgba8", "rgba16f", "bc7", "bc6h", "astc-4x4"]
Supercompression = Literal["none", "zstd"]
Seam = Literal["fov", "none"]

IDENTIFIER = b"\xabKTX 20\xbb\r\n\x1a\n"
SEAM_KEY = "cubeprobe.seam"
# Fixed so that equal input gives equal bytes (for a given libzstd version). Measured on the
# bench probe at 1024 (rgba8, 25 MB): level 3 24 ms / 1.04 MB, 6 84 ms / 0.83 MB,
# 9 123 ms / 0.80 MB. 6 keeps encoding under the render time for most of the size gain.
ZSTD_LEVEL = 6

VK_FORMAT = {"rgba8": 43, "rgba16f": 97, "bc7": 146, "bc6h": 143, "astc-4x4": 158}
# 1 for block formats (spec)
TYPE_SIZE = {"rgba8": 1, "rgba16f": 2, "bc7": 1, "bc6h": 1, "astc-4x4": 1}
DTYPE: dict[str, np.dtype[Any]] = {"rgba8": np.dtype(np.uint8), "rgba16f": np.dtype("<f2")}
SCHEME = {"none": 0, "zstd": 2}

_HEADER = struct.Struct("<12s9I4I2Q")  # identifier, 9 header words, dfd/kvd index, sgd index
_LEVEL = struct.Struct("<3Q")  # byteOffset, byteLength, uncompressedByteLength

# Data Format Descriptor constants (Khronos Data Format Specification 1.4, section 5).
_DF_VERSION = 2  # basic descriptor block version of KDF 1.3 and later, as in the KTX examples
_MODEL_RGBSDA, _PRIMARIES_BT709 = 1, 1
_TRANSFER_LINEAR, _TRANSFER_SRGB = 1, 2
_CHANNELS = (0, 1, 2, 15)  # red, green, blue, alpha
_Q_LINEAR, _Q_SIGNED, _Q_FLOAT = 0x10, 0x40, 0x80  # qualifier bits of the channelType byte
_FLOAT_M1, _FLOAT_P1 = 0xBF800000, 0x3F800000  # -1.0f and 1.0f: the nominal float range
_MODEL = {"bc7": 134, "bc6h": 133, "astc-4x4": 162}  # KHR_DF_MODEL_BC7, _BC6H, _ASTC


def texel_size(pixel: Pixel) -> int:
    """Bytes of one texel, or of one 4x4 block for the block-compressed formats."""
    return BLOCK_BYTES if is_block_compressed(pixel) else 4 * TYPE_SIZE[pixel]


def _dfd_block(pixel: Pixel) -> bytes:
    """The DFD of BC7_SRGB / BC6H_UFLOAT: one 128-bit sample per 4x4 block (KDF 1.4,
    section 5.6 and the BC7/BC6H format descriptors of its section 14)."""
    if pixel == "bc7" or pixel == "astc-4x4":  # ASTC_4x4_SRGB: the same sample (KDF 5.6)
        transfer, channel, lower, upper = _TRANSFER_SRGB, 0, 0, 0xFFFFFFFF
    else:  # BC6H_COLOR with the FLOAT qualifier, unsigned: nominal range 0.0f..1.0f
        transfer, channel, lower, upper = _TRANSFER_LINEAR, _Q_FLOAT, 0, _FLOAT_P1
    sample = struct.pack("<HBB4BII", 0, 127, channel, 0, 0, 0, 0, lower, upper)
    block_size = 24 + len(sample)
    head = struct.pack(
        "<IHH4B4B8B",
        0,  # vendorId KHRONOS | descriptorType BASICFORMAT
        _DF_VERSION,
        block_size,
        _MODEL[pixel],
        _PRIMARIES_BT709,
        transfer,
        0,  # flags: ALPHA_STRAIGHT
        *(3, 3, 0, 0),  # texelBlockDimension: 4x4x1x1, stored minus one
        BLOCK_BYTES,  # bytesPlane0
        *(0,) * 7,
    )
    return struct.pack("<I", 4 + block_size) + head + sample


def _align(offset: int, alignment: int) -> int:
    return -(-offset // alignment) * alignment


def _writer() -> str:
    try:
        return f"cubeprobe {metadata.version('cubeprobe')}"
    except metadata.PackageNotFoundError:
        return "cubeprobe 0"


def seam_value(seam: Seam) -> str:
    info = {
        "conventions": CONVENTIONS_VERSION,
        "lookupScale": "(N_L-1)/N_L" if seam == "fov" else "1",
        "mode": seam,
    }
    return json.dumps(info, sort_keys=True, separators=(",", ":"))


def _dfd(pixel: Pixel) -> bytes:
    if is_block_compressed(pixel):
        return _dfd_block(pixel)
    srgb = pixel == "rgba8"
    bits = 8 * TYPE_SIZE[pixel]
    samples = b""
    for i, channel in enumerate(_CHANNELS):
        if srgb:
            # The spec requires alpha to be flagged LINEAR when the transfer is not.
            qualifiers = _Q_LINEAR if channel == 15 else 0
            lower, upper = 0, 255
        else:
            qualifiers = _Q_FLOAT | _Q_SIGNED
            lower, upper = _FLOAT_M1, _FLOAT_P1
        samples += struct.pack(
            "<HBB4BII", i * bits, bits - 1, channel | qualifiers, 0, 0, 0, 0, lower, upper
        )
    block_size = 24 + len(samples)
    head = struct.pack(
        "<IHH4B4B8B",
        0,  # vendorId KHRONOS (17 bits) | descriptorType BASICFORMAT (15 bits) << 17
        _DF_VERSION,
        block_size,
        _MODEL_RGBSDA,
        _PRIMARIES_BT709,
        _TRANSFER_SRGB if srgb else _TRANSFER_LINEAR,
        0,  # flags: ALPHA_STRAIGHT
        *(0, 0, 0, 0),  # texelBlockDimension: 1x1x1x1, stored minus one
        texel_size(pixel),
        *(0,) * 7,  # bytesPlane1..7
    )
    return struct.pack("<I", 4 + block_size) + head + samples


def _kvd(entries: dict[str, bytes]) -> bytes:
    out = b""
    for key in sorted(entries, key=lambda k: k.encode()):
        body = key.encode() + b"\0" + entries[key]
        out += struct.pack("<I", len(body)) + body
        out += b"\0" * (_align(len(out), 4) - len(out))
    return out


def _check_levels(levels: list[np.ndarray], pixel: Pixel) -> int:
    pixel = SOURCE_PIXEL.get(pixel, pixel)  # block formats take rgba8 / rgba16f texels
    if not levels:
        raise ValueError("at least one level is required")
    size = levels[0].shape[1] if levels[0].ndim == 4 else 0
    if size < 1:
        raise ValueError(f"level 0 must have shape (6, N, N, 4), got {levels[0].shape}")
    if len(levels) > size.bit_length():  # the spec caps levels at floor(log2(N)) + 1
        raise ValueError(f"{len(levels)} levels exceed the mip chain of a {size}px face")
    for i, level in enumerate(levels):
        n = max(1, size >> i)
        if level.shape != (6, n, n, 4):
            raise ValueError(f"level {i} must have shape {(6, n, n, 4)}, got {level.shape}")
        if level.dtype.kind != DTYPE[pixel].kind or level.dtype.itemsize != TYPE_SIZE[pixel]:
            raise ValueError(
                f"level {i} must be {DTYPE[pixel].name} for {pixel}, got {level.dtype}"
            )
    return size


def encode_ktx2(
    levels: list[np.ndarray],
    *,
    pixel: Pixel,
    supercompression: Supercompression,
    seam: Seam,
    key_values: dict[str, str] | None = None,
) -> bytes:
    """Encode a cube map, `levels[0]` largest, each (6, N_L, N_L, 4), as a KTX2 file.
    For bc7/bc6h the levels are the rgba8/rgba16f texels to compress.
    `key_values` adds entries (NUL-terminated UTF-8), e.g. `cubeprobe.filter`."""
    size = _check_levels(levels, pixel)
    if pixel == "bc7" or pixel == "bc6h" or pixel == "astc-4x4":
        raw = [b"".join(compress_level(level, pixel)) for level in levels]
    else:
        raw = [np.ascontiguousarray(level, dtype=DTYPE[pixel]).tobytes() for level in levels]
    if supercompression == "zstd":
        cctx = zstandard.ZstdCompressor(level=ZSTD_LEVEL, write_content_size=True)
        stored = [cctx.compress(data) for data in raw]
        alignment = 1
    else:
        stored = raw
        alignment = math.lcm(texel_size(pixel), 4)

    dfd = _dfd(pixel)
    kvd = _kvd(
        {
            "KTXorientation": b"rd\0",
            "KTXwriter": _writer().encode() + b"\0",
            SEAM_KEY: seam_value(seam).encode() + b"\0",
            **{k: v.encode() + b"\0" for k, v in (key_values or {}).items()},
        }
    )
    dfd_offset = _HEADER.size + _LEVEL.size * len(levels)
    kvd_offset = dfd_offset + len(dfd)

    # The mip level array stores the smallest level first; the index lists level 0 first.
    offsets = [0] * len(levels)
    body = b""
    end = kvd_offset + len(kvd)
    for i in reversed(range(len(levels))):
        start = _align(end, alignment)
        body += b"\0" * (start - end) + stored[i]
        offsets[i], end = start, start + len(stored[i])

    header = _HEADER.pack(
        IDENTIFIER,
        VK_FORMAT[pixel],
        TYPE_SIZE[pixel],
        size,  # pixelWidth
        size,  # pixelHeight
        0,  # pixelDepth: cube maps are 2D
        0,  # layerCount: not an array
        6,  # faceCount
        len(levels),
        SCHEME[supercompression],
        dfd_offset,
        len(dfd),
        kvd_offset,
        len(kvd),
        0,  # sgdByteOffset: neither scheme has global data
        0,  # sgdByteLength
    )
    index = b"".join(
        _LEVEL.pack(off, len(s), len(r)) for off, s, r in zip(offsets, stored, raw, strict=True)
    )
    return header + index + dfd + kvd + body


def decode_ktx2(data: bytes) -> dict[str, Any]:
    """Parse a file written by `encode_ktx2` back into its fields and level arrays.

    Only the subset we write is supported (RGBA8 sRGB / RGBA16F / BC7 / BC6H cube maps, no or zstd
    supercompression); anything else raises ValueError.
    """
    fields = _HEADER.unpack_from(data)
    if fields[0] != IDENTIFIER:
        raise ValueError("not a KTX 2.0 file")
    names = (
        "vkFormat typeSize pixelWidth pixelHeight pixelDepth layerCount faceCount levelCount "
        "supercompressionScheme dfdByteOffset dfdByteLength kvdByteOffset kvdByteLength "
        "sgdByteOffset sgdByteLength"
    ).split()
    out: dict[str, Any] = dict(zip(names, fields[1:], strict=True))
    pixel = {v: k for k, v in VK_FORMAT.items()}.get(out["vkFormat"])
    scheme = {v: k for k, v in SCHEME.items()}.get(out["supercompressionScheme"])
    if pixel is None or scheme is None or out["faceCount"] != 6:
        raise ValueError("unsupported KTX2 variant")
    out["pixel"], out["supercompression"] = pixel, scheme

    kv: dict[str, bytes] = {}
    pos, end = out["kvdByteOffset"], out["kvdByteOffset"] + out["kvdByteLength"]
    while pos < end:
        (length,) = struct.unpack_from("<I", data, pos)
        key, _, value = data[pos + 4 : pos + 4 + length].partition(b"\0")
        kv[key.decode()] = value
        pos = _align(pos + 4 + length, 4)
    out["keyValue"] = kv
    if SEAM_KEY in kv:
        out["seam"] = json.loads(kv[SEAM_KEY].rstrip(b"\0"))

    dctx = zstandard.ZstdDecompressor()
    out["levels"] = []
    for i in range(max(1, out["levelCount"])):
        offset, length, raw_length = _LEVEL.unpack_from(data, _HEADER.size + i * _LEVEL.size)
        chunk = data[offset : offset + length]
        if scheme == "zstd":
            chunk = dctx.decompress(chunk, max_output_size=raw_length)
        n = max(1, out["pixelWidth"] >> i)
        if is_block_compressed(pixel):  # the blocks as stored: (6, bytes per face)
            out["levels"].append(np.frombuffer(chunk, np.uint8).reshape(6, -1))
            continue
        level = np.frombuffer(chunk, dtype=DTYPE[pixel]).reshape(6, n, n, 4)
        out["levels"].append(level)
    return out
