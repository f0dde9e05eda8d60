"""DirectDraw Surface (DDS) cube-map writer.

Written by hand with `struct` because no maintained Python package writes DDS cube maps:
Pillow's DDS plugin (13.0) writes one 2D surface (RGB(A)/L or BCn), without mip levels,
cube faces or float formats; imageio and Wand (ImageMagick) have no cube-map writer either;
the PyPI names with "dds" in them (pydds, tex2img, quicktex, etcpak...) are decoders or
block compressors. The layout follows Microsoft's "DDS file layout for textures", the
DDS_HEADER, DDS_PIXELFORMAT and DDS_HEADER_DXT10 reference pages.

File produced
-------------
- "DDS " magic, DDS_HEADER (124 bytes), DDS_HEADER_DXT10 (20 bytes, rgba16f only), data.
- rgba8: legacy header, 32-bit RGB with alpha, masks R 0x00ff0000, G 0x0000ff00,
  B 0x000000ff, A 0xff000000 (D3DFMT_A8R8G8B8): bytes B, G, R, A in memory. The values are
  sRGB-encoded, as in the PNG and KTX2 outputs (the legacy header cannot say so).
- rgba16f: FourCC "DX10", DXGI_FORMAT_R16G16B16A16_FLOAT, TEXTURE2D, miscFlag TEXTURECUBE,
  arraySize 1 (one cube); linear half floats.
- bc7 / bc6h: the same DX10 header with DXGI_FORMAT_BC7_UNORM_SRGB (99) or BC6H_UF16 (95),
  DDSD_LINEARSIZE with the bytes of the top level's face; 4x4 blocks (renderer.encode.bcn),
  levels under 4x4 padded to one block. The left-handed faces are mirrored as texels and
  then compressed (mirroring blocks is no byte operation).
- Faces +X, -X, +Y, -Y, +Z, -Z, each face's whole mip chain (largest first) before the next
  face; rows top first, with Direct3D's cube addressing (the same table as OpenGL's).
- Left-handed: the cube as seen in the world with X negated (`left_handed=True`). The
  engines that read DDS cube maps sample them with left-handed world vectors: Unity and
  Babylon.js are left-handed and their glTF importers negate X (UnityGLTF's
  CoordinateSpaceConversionScale is (-1, 1, 1)); three.js negates x when it samples any
  CubeTexture that is not a render target. A lookup along an engine's direction d then
  shows what the probe saw along cubeprobe's (-d.x, d.y, d.z), the same place in the scene.
  KTX2 and PNG keep cubeprobe's right-handed faces (README: Engines).
- DDSCAPS2_CUBEMAP with all six face flags; DDSCAPS_COMPLEX (a cube map is a complex
  surface) and, with mip levels, DDSCAPS_MIPMAP and DDSD_MIPMAPCOUNT.
"""

from __future__ import annotations

import struct
from typing import Any, Literal

import numpy as np

from renderer.encode.bcn import SOURCE_PIXEL, compress_face, level_bytes

Pixel = Literal["rgba8", "rgba16f", "bc7", "bc6h"]

MAGIC = b"DDS "
# DDS_HEADER.dwFlags
DDSD_CAPS, DDSD_HEIGHT, DDSD_WIDTH, DDSD_PITCH = 0x1, 0x2, 0x4, 0x8
DDSD_PIXELFORMAT, DDSD_MIPMAPCOUNT, DDSD_LINEARSIZE = 0x1000, 0x20000, 0x80000
# DDS_PIXELFORMAT.dwFlags
DDPF_ALPHAPIXELS, DDPF_FOURCC, DDPF_RGB = 0x1, 0x4, 0x40
# dwCaps, dwCaps2
DDSCAPS_COMPLEX, DDSCAPS_TEXTURE, DDSCAPS_MIPMAP = 0x8, 0x1000, 0x400000
DDSCAPS2_CUBEMAP = 0x200
DDSCAPS2_CUBEMAP_ALLFACES = 0xFC00  # POSITIVEX 0x400 ... NEGATIVEZ 0x8000
# DDS_HEADER_DXT10
# R16G16B16A16_FLOAT, BC7_UNORM_SRGB, BC6H_UF16
DXGI_FORMAT = {"rgba16f": 10, "bc7": 99, "bc6h": 95}
D3D10_RESOURCE_DIMENSION_TEXTURE2D = 3
DDS_RESOURCE_MISC_TEXTURECUBE = 0x4

A8R8G8B8_MASKS = (0x00FF0000, 0x0000FF00, 0x000000FF, 0xFF000000)
_HEADER = struct.Struct("<7I11I")  # size, flags, height, width, pitch, depth, mips, reserved
_PIXELFORMAT = struct.Struct("<2I4s5I")  # size, flags, fourCC, bit count, R, G, B, A masks
_CAPS = struct.Struct("<5I")  # caps, caps2, caps3, caps4, reserved2
_DXT10 = struct.Struct("<5I")  # dxgiFormat, dimension, miscFlag, arraySize, miscFlags2

_TEXEL_BYTES = {"rgba8": 4, "rgba16f": 8}
_DTYPE: dict[str, np.dtype[Any]] = {"rgba8": np.dtype(np.uint8), "rgba16f": np.dtype("<f2")}


def _check_levels(levels: list[np.ndarray], pixel: Pixel) -> int:
    pixel = SOURCE_PIXEL.get(pixel, pixel)  # block formats take rgba8 / rgba16f texels
    if not levels or levels[0].ndim != 4 or levels[0].shape[1] < 1:
        raise ValueError("level 0 must have shape (6, N, N, 4)")
    size = levels[0].shape[1]
    if len(levels) > size.bit_length():
        raise ValueError(f"{len(levels)} levels exceed the mip chain of a {size}px face")
    for i, level in enumerate(levels):
        n = max(1, size >> i)
        if level.shape != (6, n, n, 4):
            raise ValueError(f"level {i} must have shape {(6, n, n, 4)}, got {level.shape}")
        want = _DTYPE[pixel]
        if level.dtype.kind != want.kind or level.dtype.itemsize != want.itemsize:
            raise ValueError(f"level {i} must be {want.name} for {pixel}, got {level.dtype}")
    return size


def dds_header(size: int, levels: int, pixel: Pixel) -> bytes:
    """Magic, DDS_HEADER and (not rgba8) DDS_HEADER_DXT10 of a cube map of `levels` levels."""
    block = pixel in SOURCE_PIXEL
    flags = DDSD_CAPS | DDSD_HEIGHT | DDSD_WIDTH | DDSD_PIXELFORMAT
    flags |= DDSD_LINEARSIZE if block else DDSD_PITCH
    caps = DDSCAPS_TEXTURE | DDSCAPS_COMPLEX
    if levels > 1:
        flags |= DDSD_MIPMAPCOUNT
        caps |= DDSCAPS_MIPMAP
    pitch = level_bytes(size) if block else size * _TEXEL_BYTES[pixel]
    head = _HEADER.pack(124, flags, size, size, pitch, 0, levels, *(0,) * 11)
    if pixel == "rgba8":
        pf = _PIXELFORMAT.pack(32, DDPF_RGB | DDPF_ALPHAPIXELS, b"\0" * 4, 32, *A8R8G8B8_MASKS)
        dx10 = b""
    else:
        pf = _PIXELFORMAT.pack(32, DDPF_FOURCC, b"DX10", 0, 0, 0, 0, 0)
        dx10 = _DXT10.pack(
            DXGI_FORMAT[pixel],
            D3D10_RESOURCE_DIMENSION_TEXTURE2D,
            DDS_RESOURCE_MISC_TEXTURECUBE,
            1,  # arraySize: one cube (the six faces are implied by TEXTURECUBE)
            0,  # miscFlags2: alpha mode unknown, as legacy readers assume
        )
    caps_block = _CAPS.pack(caps, DDSCAPS2_CUBEMAP | DDSCAPS2_CUBEMAP_ALLFACES, 0, 0, 0)
    return MAGIC + head + pf + caps_block + dx10


# Left-handed: face f of the file is face _LH_SOURCE[f] mirrored left to right. (Face +X at
# (sc, tc) must hold what -X holds at (-sc, tc): both look along cubeprobe's (-1, -tc, -sc),
# the file's (1, -tc, -sc) with X negated; likewise the other faces, whose sc axis is +-X.)
_LH_SOURCE = (1, 0, 2, 3, 4, 5)


def encode_dds(levels: list[np.ndarray], *, pixel: Pixel, left_handed: bool = False) -> bytes:
    """Encode a cube map, `levels[0]` largest, each (6, N_L, N_L, 4) RGBA in cubeprobe's
    faces, as a DDS file; `left_handed` writes the cube of the world with X negated (what
    the service delivers), else the faces as given."""
    size = _check_levels(levels, pixel)
    if pixel == "bc7" or pixel == "bc6h":
        parts = [dds_header(size, len(levels), pixel)]
        for face in range(6):
            for level in levels:
                src = level[_LH_SOURCE[face], :, ::-1] if left_handed else level[face]
                parts.append(compress_face(src, pixel))
        return b"".join(parts)
    arrays = [np.ascontiguousarray(level, dtype=_DTYPE[pixel]) for level in levels]
    if pixel == "rgba16f":
        # One u64 per texel: the mirrored copy moves whole texels, ten times faster than
        # moving half floats (measured at 1024: 0.03 against 0.3 ms per face).
        arrays = [a.view(np.dtype("<u8"))[..., 0] for a in arrays]
    parts = [dds_header(size, len(levels), pixel)]
    for face in range(6):
        for a in arrays:
            src = a[_LH_SOURCE[face], :, ::-1] if left_handed else a[face]
            if pixel == "rgba8":  # A8R8G8B8 little-endian: bytes B, G, R, A
                # Channel by channel: faster here than a u32 byte swap or an index array.
                out = np.empty(src.shape, np.uint8)
                out[..., 0], out[..., 1], out[..., 2] = src[..., 2], src[..., 1], src[..., 0]
                out[..., 3] = src[..., 3]
                parts.append(out.tobytes())
            else:
                parts.append(np.ascontiguousarray(src).tobytes())
    return b"".join(parts)
