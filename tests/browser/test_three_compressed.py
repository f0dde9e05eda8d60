"""Issue 24 in Chromium (SwiftShader) with the real `three` npm package: the block-compressed
KTX2 probes (bc7, bc6h, astc-4x4) through three's stock KTX2Loader and through cubeprobe-three.js.

Reference: the direction sky's radiance along unit d is 0.5 d + 0.5 (linear). Raw lookups
are written linear into an 8-bit target; the background canvas is sRGB-encoded and decoded
here with the sRGB formula (IEC 61966-2-1), not with the project's code.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request

from .engine_pages import engine_page

# The six axes and four directions near cube corners, one in each of four octants: not the
# exact corners, where SwiftShader's seamless lookup of a corner texel returns another face's
# value (measured: along (1, 1, 1) it gives the sky of (1, 1, -1)).
DIRS = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1),
        (1, 0.9, 0.8), (-0.8, 1, 0.9), (0.9, -0.8, 1), (1, 0.8, -0.9)]  # fmt: skip
TOLERANCE = 0.03  # linear units, the bound
FILES = {
    "bc7.ktx2": {"pixel": "bc7"},
    "bc7-zstd.ktx2": {"pixel": "bc7", "supercompression": "zstd"},
    "bc6h.ktx2": {"pixel": "bc6h"},
    "astc-4x4.ktx2": {"pixel": "astc-4x4"},
}
FORMAT = {"bc7": "RGBA_BPTC_Format", "bc6h": "RGB_BPTC_UNSIGNED_Format",
          "astc-4x4": "RGBA_ASTC_4x4_Format"}  # fmt: skip


def unit_dirs() -> list[list[float]]:
    return [list(np.asarray(d, float) / np.linalg.norm(d)) for d in DIRS]


def sky(d: list[float]) -> np.ndarray:
    return 0.5 * np.asarray(d) + 0.5


def srgb_to_linear(c8: Any) -> np.ndarray:
    c = np.asarray(c8, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


@pytest.fixture(scope="module")
def page(browser: Any) -> Iterator[Any]:
    files = {}
    for name, fields in FILES.items():
        sky = {"background": {"type": "direction"}}
        req = validate_request(
            {"size": 64, "format": "ktx2", "mipmaps": True, "scene": sky, **fields}
        )
        files[name] = render_request(req).data
    with engine_page(browser, files, "index.html") as p:
        yield p


def lookups(raw: list[int]) -> np.ndarray:
    return np.asarray(raw, dtype=np.float64).reshape(len(DIRS), 4)[:, :3] / 255.0


@pytest.mark.parametrize("name", list(FILES))
def test_stock_ktx2loader_and_our_loader(page: Any, name: str) -> None:
    dirs = unit_dirs()
    out = page.evaluate("(a) => harness.compressedCube(a)", {"url": f"/files/{name}", "dirs": dirs})
    # The extensions these formats need (SwiftShader offers both; ASTC with the "ldr" profile).
    assert {"EXT_texture_compression_bptc", "WEBGL_compressed_texture_astc"} <= set(
        out["extensions"]
    )
    want = np.stack([sky(d) for d in dirs])
    fmt = out["formats"]
    stock = out["stock"]
    pixel = name.removesuffix(".ktx2").removesuffix("-zstd")
    if pixel != "bc6h":
        assert stock.get("error") is None, stock
        assert stock["isCompressedCubeTexture"] and stock["className"] == "CompressedCubeTexture"
        assert (stock["faces"], stock["levels"]) == (6, 7)
        assert stock["format"] == fmt[FORMAT[pixel]]
        assert stock["colorSpace"] == fmt["SRGBColorSpace"]
        # Raw GL lookups of the stock loader's cube: the file's right-handed faces.
        err = np.abs(lookups(stock["raw"]) - want).max()
        assert err <= TOLERANCE, (name, "stock raw", err)
    else:
        # three 0.187's KTX2Loader has no VK_FORMAT_BC6H_UFLOAT_BLOCK (143) in its format
        # table (examples/jsm/loaders/KTX2Loader.js FORMAT_MAP); it rejects the file.
        assert stock == {"error": "THREE.KTX2Loader: Unsupported vkFormat: 143"}
    ours = out["ours"]
    assert ours["className"] == "CompressedCubeTexture" and ours["levels"] == 7
    assert ours["pixel"] == pixel and ours["loader"] == "ktx-parse"
    hdr = pixel == "bc6h"
    assert ours["format"] == fmt[FORMAT[pixel]]
    assert ours["colorSpace"] == fmt["LinearSRGBColorSpace" if hdr else "SRGBColorSpace"]
    err = np.abs(lookups(ours["raw"]) - want).max()
    assert err <= TOLERANCE, (name, "our raw", err)
    # scene.background: three's own cube sampling of our texture shows the sky at d.
    seen = srgb_to_linear(out["background"])
    err = np.abs(seen - want).max()
    assert err <= TOLERANCE, (name, "background", err, seen.round(3).tolist())
