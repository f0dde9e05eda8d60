"""DDS cube maps (issue 15), read back with a parser written here from Microsoft's DDS
reference pages (DDS_HEADER, DDS_PIXELFORMAT, DDS_HEADER_DXT10, "DDS file layout for
textures"), not from the encoder: every header field, the face and mip order, and the texels
of the direction sky."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.analytic import (
    direction_sky,
    direction_sky_footprint,
    srgb8,
    with_shared_edges_averaged,
)

# Values from the reference pages, spelled out here on purpose.
FLAGS = {"CAPS": 0x1, "HEIGHT": 0x2, "WIDTH": 0x4, "PITCH": 0x8, "PIXELFORMAT": 0x1000,
         "MIPMAPCOUNT": 0x20000, "LINEARSIZE": 0x80000, "DEPTH": 0x800000}  # fmt: skip
PF_ALPHAPIXELS, PF_FOURCC, PF_RGB = 0x1, 0x4, 0x40
CAPS_COMPLEX, CAPS_TEXTURE, CAPS_MIPMAP = 0x8, 0x1000, 0x400000
CAPS2_CUBEMAP = 0x200
CAPS2_FACES = [0x400, 0x800, 0x1000, 0x2000, 0x4000, 0x8000]  # +X -X +Y -Y +Z -Z
DXGI_R16G16B16A16_FLOAT, DIMENSION_TEXTURE2D, MISC_TEXTURECUBE = 10, 3, 0x4


@dataclass
class Dds:
    header: dict[str, Any]
    pixelformat: dict[str, Any]
    dx10: dict[str, Any] | None
    faces: list[list[np.ndarray]]  # [face][level] -> (n, n, 4) RGBA


def parse_dds(data: bytes) -> Dds:
    assert data[:4] == b"DDS ", "magic"
    names = ["size", "flags", "height", "width", "pitchOrLinearSize", "depth", "mipMapCount"]
    values = struct.unpack_from("<7I", data, 4)
    header: dict[str, Any] = dict(zip(names, values, strict=True))
    header["reserved1"] = struct.unpack_from("<11I", data, 4 + 28)
    pf_names = ["size", "flags", "fourCC", "rgbBitCount", "rMask", "gMask", "bMask", "aMask"]
    pf_values = struct.unpack_from("<2I4s5I", data, 4 + 72)
    pixelformat = dict(zip(pf_names, pf_values, strict=True))
    caps = struct.unpack_from("<5I", data, 4 + 104)
    header.update(caps=caps[0], caps2=caps[1], caps3=caps[2], caps4=caps[3], reserved2=caps[4])
    offset = 4 + 124
    dx10 = None
    if pixelformat["flags"] & PF_FOURCC and pixelformat["fourCC"] == b"DX10":
        keys = ["dxgiFormat", "resourceDimension", "miscFlag", "arraySize", "miscFlags2"]
        dx10 = dict(zip(keys, struct.unpack_from("<5I", data, offset), strict=True))
        offset += 20
    dtype: np.dtype[Any]
    if dx10 is not None:
        assert dx10["dxgiFormat"] == DXGI_R16G16B16A16_FLOAT
        texel, dtype, order = 8, np.dtype("<f2"), [0, 1, 2, 3]
    else:
        assert pixelformat["rgbBitCount"] == 32
        texel, dtype = 4, np.dtype(np.uint8)
        # Each mask picks one byte of a little-endian 32-bit texel: mask 0x00ff0000 is byte 2.
        masks = [pixelformat[k] for k in ("rMask", "gMask", "bMask", "aMask")]
        order = [[0xFF << (8 * b) for b in range(4)].index(m) for m in masks]
    levels = header["mipMapCount"] if header["flags"] & FLAGS["MIPMAPCOUNT"] else 1
    faces = []
    for _face in range(6):  # a cube stores each face's whole mip chain before the next face
        chain = []
        for level in range(levels):
            n = max(1, header["width"] >> level)
            raw = np.frombuffer(data, dtype=dtype, count=n * n * 4, offset=offset)
            chain.append(raw.reshape(n, n, 4)[..., order])
            offset += n * n * texel
        faces.append(chain)
    assert offset == len(data), "trailing bytes"
    return Dds(header, pixelformat, dx10, faces)


def levels_of(dds: Dds) -> list[np.ndarray]:
    """[level] -> (6, n, n, 4), the renderer's layout."""
    return [np.stack([f[lv] for f in dds.faces]) for lv in range(len(dds.faces[0]))]


def dds_request(size: int, pixel: str, mipmaps: bool, seam: str = "fov") -> Any:
    return validate_request(
        {
            "size": size,
            "seam": seam,
            "format": "dds",
            "pixel": pixel,
            "mipmaps": mipmaps,
            "scene": {"background": {"type": "direction"}},
        }  # fmt: skip
    )


@pytest.mark.parametrize("mipmaps", [False, True])
@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
def test_every_header_field(pixel: str, mipmaps: bool) -> None:
    size = 16
    result = render_request(dds_request(size, pixel, mipmaps))
    assert (result.media_type, result.extension) == ("image/vnd-ms.dds", "dds")
    dds = parse_dds(result.data)
    h, pf = dds.header, dds.pixelformat
    levels = 5 if mipmaps else 1
    want_flags = FLAGS["CAPS"] | FLAGS["HEIGHT"] | FLAGS["WIDTH"] | FLAGS["PIXELFORMAT"]
    want_flags |= FLAGS["PITCH"] | (FLAGS["MIPMAPCOUNT"] if mipmaps else 0)
    assert h["size"] == 124 and h["flags"] == want_flags
    assert (h["width"], h["height"], h["depth"], h["mipMapCount"]) == (size, size, 0, levels)
    assert h["pitchOrLinearSize"] == size * (4 if pixel == "rgba8" else 8)  # bytes per row
    assert h["reserved1"] == (0,) * 11 and h["reserved2"] == 0
    assert h["caps"] == CAPS_TEXTURE | CAPS_COMPLEX | (CAPS_MIPMAP if mipmaps else 0)
    assert h["caps2"] == CAPS2_CUBEMAP | sum(CAPS2_FACES)
    assert (h["caps3"], h["caps4"]) == (0, 0)
    assert pf["size"] == 32
    if pixel == "rgba8":
        assert pf["flags"] == PF_RGB | PF_ALPHAPIXELS and pf["fourCC"] == b"\0\0\0\0"
        assert pf["rgbBitCount"] == 32
        masks = (pf["rMask"], pf["gMask"], pf["bMask"], pf["aMask"])
        assert masks == (0x00FF0000, 0x0000FF00, 0x000000FF, 0xFF000000)
        assert dds.dx10 is None
    else:
        assert pf["flags"] == PF_FOURCC and pf["fourCC"] == b"DX10"
        want = [DXGI_R16G16B16A16_FLOAT, DIMENSION_TEXTURE2D, MISC_TEXTURECUBE, 1, 0]
        assert dds.dx10 is not None and list(dds.dx10.values()) == want
    texel = 4 if pixel == "rgba8" else 8
    body = 6 * texel * sum(max(1, size >> i) ** 2 for i in range(levels))
    assert len(result.data) == 4 + 124 + (20 if pixel == "rgba16f" else 0) + body


@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
def test_face_and_mip_order_and_byte_order(pixel: str) -> None:
    """Distinct values per face, level and channel land where the parser expects them."""
    from renderer.encode.dds import encode_dds

    size = 8
    levels = []
    for lv in range(4):
        n = size >> lv
        a = np.zeros((6, n, n, 4))
        for f in range(6):
            a[f] = [f * 10 + lv, 100 + f, 200 + lv, 250]  # R, G, B, A
        a[:, 0, -1, 0] += 1  # row 0, last column, column 1: rows top first, left texel first
        levels.append(a.astype(np.uint8) if pixel == "rgba8" else (a / 256).astype("<f2"))
    dds = parse_dds(encode_dds(levels, pixel=pixel))  # type: ignore[arg-type]
    for f in range(6):
        for lv in range(4):
            assert np.array_equal(dds.faces[f][lv], levels[lv][f]), (f, lv)
    if pixel == "rgba8":  # raw bytes of +X level 0, texel 0: B, G, R, A
        assert encode_dds(levels, pixel="rgba8")[128:132] == bytes([200, 100, 0, 250])


@pytest.mark.parametrize("seam", ["fov", "none"])
@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
def test_direction_sky_texels(pixel: str, seam: str) -> None:
    size = 64
    levels = levels_of(parse_dds(render_request(dds_request(size, pixel, True, seam)).data))
    assert [lv.shape[1] for lv in levels] == [64, 32, 16, 8, 4, 2, 1]
    for lv in levels:
        n = lv.shape[1]
        if n < 2:  # 1x1 with fov: one texel, the mean over the whole cube, on all six faces
            assert seam == "none" or (lv == lv[0]).all()
            continue
        ref = direction_sky(n, seam) if n == size else direction_sky_footprint(n, seam)
        if seam == "fov" and n < size:
            ref = with_shared_edges_averaged(ref)
        # Left-handed: each texel shows the scene along its direction with x negated, and
        # the sky's red is 0.5 * x + 0.5.
        ref = ref.copy()  # the footprint reference is shared, read-only, by the whole run
        ref[..., 0] = 1.0 - ref[..., 0]
        if lv.dtype == np.uint8:
            assert np.abs(lv[..., :3].astype(np.int64) - srgb8(ref)).max() <= 1, n
            assert (lv[..., 3] == 255).all()
        else:
            assert np.abs(lv[..., :3].astype(np.float64) - ref).max() <= 2e-3, n
            assert (lv[..., 3] == 1.0).all()


def test_the_ktx2_cube_mirrored() -> None:
    """The same texels as the KTX2 file of the request, +X and -X swapped and each face
    mirrored left to right (what test_direction_sky_texels pins analytically)."""
    from tests.readers import levels_from_ktx2

    fields = {"size": 32, "mipmaps": True, "scene": {"background": {"type": "direction"}}}
    ktx = levels_from_ktx2(render_request(validate_request({**fields, "format": "ktx2"})).data)
    dds = levels_of(parse_dds(render_request(validate_request({**fields, "format": "dds"})).data))
    assert len(ktx) == len(dds) == 6
    for a, b in zip(ktx, dds, strict=True):
        assert np.array_equal(a[[1, 0, 2, 3, 4, 5], :, ::-1], b)


@pytest.mark.parametrize(
    ("fields", "where"),
    [
        ({"layout": "equirect"}, "layout"),
        ({"supercompression": "zstd"}, "supercompression"),
        ({"pixel": "rgba32f"}, "pixel"),
    ],
)
def test_rules(fields: dict[str, Any], where: str) -> None:
    from pydantic import ValidationError

    with pytest.raises(ValidationError) as exc:
        validate_request({"format": "dds", **fields})
    assert exc.value.errors()[0]["loc"][0] == where
    validate_request({"format": "dds", "mipmaps": True, "pixel": "rgba16f"})


def test_rejects_bad_levels() -> None:
    from renderer.encode.dds import encode_dds

    with pytest.raises(ValueError, match="level 1"):
        encode_dds([np.zeros((6, 4, 4, 4), np.uint8), np.zeros((6, 3, 3, 4), np.uint8)],
                   pixel="rgba8")  # fmt: skip
    with pytest.raises(ValueError, match="float16"):
        encode_dds([np.zeros((6, 4, 4, 4), np.uint8)], pixel="rgba16f")
