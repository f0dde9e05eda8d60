"""pixel "bc7" / "bc6h" (issue 24), read back with outside decoders only.

The DDS files are sliced into surfaces with offsets computed here from Microsoft's DDS
reference ("DDS file layout for textures": DDS_HEADER, DDS_HEADER_DXT10, face-major mip
chains; BCn surfaces are max(1, ceil(n/4))^2 blocks of 16 bytes); each surface is wrapped in
a one-surface DDS header built here and decoded by Pillow's DDS plugin (its BC6H decoder
returns 8-bit RGB of the linear values, clamped to [0, 1]). The KTX2 files are parsed with
ktx-parse under Node; their blocks go through the same Pillow decode.
"""

from __future__ import annotations

import base64
import io
import struct
from functools import cache
from typing import Any

import numpy as np
import pytest
from PIL import Image

from renderer.pipeline import render_request
from renderer.request.examples import LIGHTS_EXAMPLE, OBJECTS_EXAMPLE
from renderer.validate import validate_request
from tests.analytic import shared_texels
from tests.readers import ktx_parse

DXGI = {"bc7": 99, "bc6h": 95}  # BC7_UNORM_SRGB, BC6H_UF16 (DXGI_FORMAT enumeration)
# VkFormat values from the Vulkan spec (131 is BC1_RGB_UNORM_BLOCK, not BC6H).
VK = {"bc7": 146, "bc6h": 143}  # VK_FORMAT_BC7_SRGB_BLOCK, VK_FORMAT_BC6H_UFLOAT_BLOCK
SOURCE = {"bc7": "rgba8", "bc6h": "rgba16f"}
DIRECTION = {"background": {"type": "direction"}}
LIT = {  # the OpenAPI example scene: a lit sphere on a plane, with shadows and sky light
    "background": {"type": "color", "color": [0.5, 0.7, 1.0]},
    "lights": LIGHTS_EXAMPLE,
    "objects": OBJECTS_EXAMPLE,
}


def blocks(n: int) -> int:
    return max(1, -(-n // 4))


@cache
def rendered(fmt: str, pixel: str, size: int, mipmaps: bool, scheme: str, lit: bool) -> bytes:
    fields: dict[str, Any] = {"size": size, "format": fmt, "pixel": pixel, "mipmaps": mipmaps}
    if scheme != "none":
        fields["supercompression"] = scheme
    fields["scene"] = LIT if lit else DIRECTION
    return render_request(validate_request(fields)).data


def dds_surfaces(data: bytes, pixel: str) -> list[list[bytes]]:
    """[face][level] block bytes, by the DDS reference's offsets."""
    assert data[:4] == b"DDS "
    flags, height, width, linear, _, mips = struct.unpack_from("<6I", data, 8)
    assert height == width and flags & 0x80000 and linear == blocks(width) ** 2 * 16
    assert data[84:88] == b"DX10"
    dxgi, dim, misc, array = struct.unpack_from("<4I", data, 128)
    assert (dxgi, dim, misc, array) == (DXGI[pixel], 3, 0x4, 1)
    pos, faces = 148, []
    for _ in range(6):
        chain = []
        for lv in range(max(1, mips)):
            length = blocks(max(1, width >> lv)) ** 2 * 16
            chain.append(data[pos : pos + length])
            pos += length
        faces.append(chain)
    assert pos == len(data)
    return faces


def pillow_decode(surface: bytes, n: int, pixel: str) -> np.ndarray:
    """One BCn surface decoded by Pillow, (n, n, 3) floats in [0, 1]: sRGB values for bc7,
    linear ones (8-bit, clamped) for bc6h."""
    m = 4 * blocks(n)
    head = struct.pack("<7I11I", 124, 0x1 | 0x2 | 0x4 | 0x1000 | 0x80000, m, m, len(surface),
                       0, 1, *(0,) * 11)  # fmt: skip
    pf = struct.pack("<2I4s5I", 32, 0x4, b"DX10", 0, 0, 0, 0, 0)
    caps = struct.pack("<5I", 0x1000, 0, 0, 0, 0)
    dx10 = struct.pack("<5I", DXGI[pixel], 3, 0, 1, 0)
    with Image.open(io.BytesIO(b"DDS " + head + pf + caps + dx10 + surface)) as im:
        rgb = np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0
    return rgb[:n, :n]


def decoded(faces: list[list[bytes]], size: int, pixel: str) -> list[np.ndarray]:
    """[level] -> (6, n, n, 3)"""
    out = []
    for lv in range(len(faces[0])):
        n = max(1, size >> lv)
        out.append(np.stack([pillow_decode(faces[f][lv], n, pixel) for f in range(6)]))
    return out


def ktx2_faces(data: bytes, pixel: str, size: int) -> list[list[bytes]]:
    info = ktx_parse(data)
    assert (info["vkFormat"], info["typeSize"], info["faceCount"]) == (VK[pixel], 1, 6)
    (dfd,) = info["dfd"]
    assert dfd["colorModel"] == {"bc7": 134, "bc6h": 133}[pixel]
    assert dfd["texelBlockDimension"] == [3, 3, 0, 0] and dfd["bytesPlane"][0] == 16
    assert dfd["transferFunction"] == (2 if pixel == "bc7" else 1)
    (sample,) = dfd["samples"]
    assert (sample["bitOffset"], sample["bitLength"], sample["channelType"]) == (0, 127, 0)
    assert sample["qualifiers"] == (0 if pixel == "bc7" else 0x80)
    # KDF: UNORM/sRGB blocks 0..0xFFFFFFFF; UFLOAT 0.0f..1.0f (what KTX-Software writes).
    want = (0, 0xFFFFFFFF) if pixel == "bc7" else (0, 0x3F800000)
    assert (sample["lower"], sample["upper"], sample["samplePosition"]) == (*want, [0, 0, 0, 0])
    assert (dfd["flags"], dfd["colorPrimaries"], dfd["versionNumber"]) == (0, 1, 2)
    faces: list[list[bytes]] = [[] for _ in range(6)]
    for lv, entry in enumerate(info["levels"]):
        raw = base64.b64decode(entry["data"])
        per_face = blocks(max(1, size >> lv)) ** 2 * 16
        assert len(raw) == 6 * per_face
        for f in range(6):
            faces[f].append(raw[f * per_face : (f + 1) * per_face])
    return faces


def source(pixel: str, size: int, lit: bool, fmt: str) -> list[np.ndarray]:
    """The uncompressed texels of the same request, as (6, n, n, 3) floats like `decoded`:
    from the KTX2 (right-handed faces) or DDS (left-handed) file."""
    from tests.test_dds import levels_of, parse_dds

    data = rendered(fmt, SOURCE[pixel], size, True, "none", lit)
    if fmt == "ktx2":
        info = ktx_parse(data)
        dtype = np.uint8 if pixel == "bc7" else np.float16
        levels = []
        for lv, entry in enumerate(info["levels"]):
            n = max(1, size >> lv)
            raw = np.frombuffer(base64.b64decode(entry["data"]), dtype=dtype)
            levels.append(raw.reshape(6, n, n, 4))
    else:
        levels = levels_of(parse_dds(data))
    if pixel == "bc7":
        return [lv[..., :3].astype(np.float64) / 255.0 for lv in levels]
    # What Pillow's 8-bit BC6H output can show: linear values clamped to [0, 1].
    return [np.clip(lv[..., :3].astype(np.float64), 0, 1) for lv in levels]


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a - b) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(1.0 / mse)


def edge_mismatch(level: np.ndarray) -> float:
    """Largest spread of the decoded values over the texels that share one direction."""
    worst = 0.0
    for group in shared_texels(level.shape[1]):
        vals = np.stack([level[t] for t in group])
        worst = max(worst, float((vals.max(axis=0) - vals.min(axis=0)).max()))
    return worst


GOAL = {"bc7": 42.0, "bc6h": 40.0}
# Measured floors (dB, 1 below the figure) of the direction sky's small levels, where one
# 4x4 block spans a two-dimensional colour gradient that one BCn endpoint line cannot hold.
SKY_FLOOR = {"bc7": {16: 38.5, 8: 32.0, 4: 24.0}, "bc6h": {16: 33.5, 8: 27.5, 4: 19.0}}


def goal(pixel: str, n: int, lit: bool) -> float:
    if n < 4:  # one padded block: checked by value (30 dB), PSNR is not meaningful there
        return 30.0
    return GOAL[pixel] if lit or n >= 32 else SKY_FLOOR[pixel][n]


@pytest.mark.parametrize("pixel", ["bc7", "bc6h"])
@pytest.mark.parametrize("lit", [False, True])
def test_dds_decodes_to_the_source(pixel: str, lit: bool) -> None:
    size = 32
    data = rendered("dds", pixel, size, True, "none", lit)
    got = decoded(dds_surfaces(data, pixel), size, pixel)
    want = source(pixel, size, lit, "dds")
    assert [lv.shape[1] for lv in got] == [32, 16, 8, 4, 2, 1]
    for lv, (a, b) in enumerate(zip(got, want, strict=True)):
        assert psnr(a, b) >= goal(pixel, a.shape[1], lit), (lv, psnr(a, b))


@pytest.mark.parametrize("pixel", ["bc7", "bc6h"])
@pytest.mark.parametrize("scheme", ["none", "zstd"])
def test_ktx2_holds_the_dds_texels(pixel: str, scheme: str) -> None:
    """The KTX2 decodes to the DDS's texels with +X/-X swapped and faces mirrored (the DDS
    is left-handed), within the encoder's error on each side."""
    size = 16
    k = decoded(ktx2_faces(rendered("ktx2", pixel, size, True, scheme, False), pixel, size),
                size, pixel)  # fmt: skip
    d = decoded(dds_surfaces(rendered("dds", pixel, size, True, "none", False), pixel),
                size, pixel)  # fmt: skip
    src = source(pixel, size, False, "ktx2")
    for lv, (a, b, s) in enumerate(zip(k, d, src, strict=True)):
        assert psnr(a, s) >= goal(pixel, a.shape[1], False), lv
        # The DDS compresses the mirrored texels: other blocks, the same picture.
        assert psnr(a[[1, 0, 2, 3, 4, 5], :, ::-1], b) >= goal(pixel, a.shape[1], False) - 3, lv


@pytest.mark.parametrize("pixel", ["bc7", "bc6h"])
def test_uncompressed_and_zstd_ktx2_hold_the_same_blocks(pixel: str) -> None:
    size = 8
    a = ktx2_faces(rendered("ktx2", pixel, size, False, "none", False), pixel, size)
    b = ktx2_faces(rendered("ktx2", pixel, size, False, "zstd", False), pixel, size)
    assert a == b


@pytest.mark.parametrize("pixel", ["bc7", "bc6h"])
def test_seam_mismatch_is_bounded(pixel: str) -> None:
    """12-edge spread of the decoded faces in 8-bit steps, every level from 4x4 up (the
    source's is 0): the bounds measured on the direction sky at 64 (docs/outputs.md)."""
    size = 64
    got = decoded(dds_surfaces(rendered("dds", pixel, size, True, "none", False), pixel),
                  size, pixel)  # fmt: skip
    bound = {"bc7": {64: 3, 32: 4, 16: 7, 8: 20, 4: 41},
             "bc6h": {64: 5, 32: 7, 16: 9, 8: 26, 4: 103}}[pixel]  # fmt: skip
    for lv in got:
        n = lv.shape[1]
        if n >= 4:
            assert round(edge_mismatch(lv) * 255) <= bound[n], (n, edge_mismatch(lv) * 255)


@pytest.mark.parametrize("pixel", ["bc7", "bc6h"])
def test_rules(pixel: str) -> None:
    with pytest.raises(Exception, match="needs format 'ktx2' or 'dds'"):
        validate_request({"pixel": pixel})
    a = validate_request({"format": "ktx2", "pixel": pixel})
    b = validate_request({"format": "ktx2", "pixel": SOURCE[pixel]})
    from renderer.cache_key import cache_key

    assert cache_key(a) != cache_key(b)


@pytest.mark.parametrize("pixel", ["bc7", "bc6h"])
def test_sizes_not_multiples_of_4_are_padded(pixel: str) -> None:
    """A 6px face: the headers keep 6, 3, 1; each level is whole 4x4 blocks whose first
    n x n texels are the level (the rest replicate its last row and column)."""
    size = 6
    data = rendered("dds", pixel, size, True, "none", False)
    assert struct.unpack_from("<2I", data, 12) == (6, 6)
    faces = dds_surfaces(data, pixel)
    assert [len(s) for s in faces[0]] == [4 * 16, 16, 16]
    got = decoded(faces, size, pixel)
    want = source(pixel, size, False, "dds")
    floor = {"bc7": 24.0, "bc6h": 19.0}[pixel]  # measured on the 3px level: 24.7, 19.8 dB
    for a, b in zip(got, want, strict=True):
        assert psnr(a, b) >= floor, (a.shape, psnr(a, b))
    k = ktx_parse(rendered("ktx2", pixel, size, True, "zstd", False))
    assert (k["pixelWidth"], k["pixelHeight"], k["levelCount"]) == (6, 6, 3)
    assert [lv["uncompressedByteLength"] for lv in k["levels"]] == [6 * 64, 6 * 16, 6 * 16]


@pytest.mark.parametrize(("pixel", "filt"), [("bc6h", "lambertian"), ("bc7", "lambertian")])
def test_filtered_maps(pixel: str, filt: str) -> None:
    """The filters' levels are compressed like radiance levels (level 0 against the
    uncompressed file of the same filter)."""
    size = 16

    def dds(p: str) -> bytes:
        fields = {"size": size, "format": "dds", "pixel": p, "filter": filt, "scene": DIRECTION}
        return render_request(validate_request(fields)).data

    from tests.test_dds import levels_of, parse_dds

    got = decoded(dds_surfaces(dds(pixel), pixel), size, pixel)
    ref = levels_of(parse_dds(dds(SOURCE[pixel])))
    assert len(got) == len(ref)
    scale = 255.0 if pixel == "bc7" else 1.0
    want = np.clip(ref[0][..., :3].astype(np.float64) / scale, 0, 1)
    assert psnr(got[0], want) >= 38.0, psnr(got[0], want)
