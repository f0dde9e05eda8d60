"""pixel "astc-4x4" (issue 24), read back with outside code only: the KTX2 is parsed by
ktx-parse under Node and its blocks decoded by texture2ddecoder (an ASTC decoder of its own,
not Arm's astcenc, which encodes them), against the rgba8 KTX2 of the same request."""

from __future__ import annotations

import base64

import numpy as np
import pytest

from renderer.validate import validate_request
from tests.readers import ktx_parse, levels_from_ktx2
from tests.test_bcn import blocks, psnr, rendered

VK_ASTC_4X4_SRGB = 158  # VkFormat (Vulkan spec)
KHR_DF_MODEL_ASTC = 162  # Khronos Data Format Specification


def decode(block_bytes: bytes, n: int) -> np.ndarray:
    """ASTC 4x4 blocks of an n x n face (padded to whole blocks) -> (n, n, 3) in [0, 1]."""
    try:
        import texture2ddecoder
    except ImportError:
        pytest.fail("the ASTC tests need texture2ddecoder: pip install -e '.[test]'")
    m = 4 * blocks(n)
    bgra = np.frombuffer(texture2ddecoder.decode_astc(block_bytes, m, m, 4, 4), np.uint8)
    return bgra.reshape(m, m, 4)[:n, :n, [2, 1, 0]] / 255.0


def faces(data: bytes, size: int) -> list[np.ndarray]:
    """[level] -> (6, n, n, 3) decoded, after checking the header and the DFD."""
    info = ktx_parse(data)
    assert (info["vkFormat"], info["typeSize"], info["faceCount"]) == (VK_ASTC_4X4_SRGB, 1, 6)
    (dfd,) = info["dfd"]
    assert (dfd["colorModel"], dfd["transferFunction"], dfd["colorPrimaries"]) == (
        KHR_DF_MODEL_ASTC, 2, 1,
    )  # fmt: skip
    assert dfd["texelBlockDimension"] == [3, 3, 0, 0] and dfd["bytesPlane"][0] == 16
    (sample,) = dfd["samples"]
    assert (sample["bitOffset"], sample["bitLength"], sample["channelType"]) == (0, 127, 0)
    assert (sample["lower"], sample["upper"]) == (0, 0xFFFFFFFF)
    out = []
    for lv, entry in enumerate(info["levels"]):
        n = max(1, size >> lv)
        raw = base64.b64decode(entry["data"])
        per_face = blocks(n) ** 2 * 16
        assert len(raw) == 6 * per_face
        out.append(np.stack([decode(raw[f * per_face : (f + 1) * per_face], n) for f in range(6)]))
    return out


@pytest.mark.parametrize("lit", [False, True])
def test_ktx2_decodes_to_the_rgba8_texels(lit: bool) -> None:
    size = 32
    got = faces(rendered("ktx2", "astc-4x4", size, True, "none", lit), size)
    want = [lv[..., :3] / 255.0 for lv in levels_from_ktx2(rendered("ktx2", "rgba8", size, True,
                                                                    "none", lit))]  # fmt: skip
    # Measured (levels 32, 16, 8, 4): sky 43.9 / 39.1 / 32.7 / 27.8 dB (the floors, 1 below;
    # small sky levels are 2-D gradients in one block, as with BC7), lit 58.6 / 54.1 / 52.6
    # / 55.4 (the goal of 42 applies).
    floor = {32: 42.9, 16: 38.1, 8: 31.7, 4: 26.8} if not lit else {}
    for a, b in zip(got, want, strict=True):
        n = a.shape[1]
        assert psnr(a, b) >= (floor.get(n, 42.0) if n >= 4 else 30.0), (n, psnr(a, b))


def test_zstd_holds_the_same_blocks_and_odd_sizes_are_padded() -> None:
    a = ktx_parse(rendered("ktx2", "astc-4x4", 6, True, "none", False))
    b = ktx_parse(rendered("ktx2", "astc-4x4", 6, True, "zstd", False))
    assert [lv["data"] for lv in a["levels"]] == [lv["data"] for lv in b["levels"]]
    assert (a["pixelWidth"], a["levelCount"]) == (6, 3)
    assert [lv["uncompressedByteLength"] for lv in a["levels"]] == [6 * 64, 6 * 16, 6 * 16]


def test_astc_is_ktx2_only() -> None:
    with pytest.raises(Exception, match="'astc-4x4' needs format 'ktx2'"):
        validate_request({"format": "dds", "pixel": "astc-4x4"})
    with pytest.raises(Exception, match="'astc-4x4' needs format 'ktx2'"):
        validate_request({"pixel": "astc-4x4"})
