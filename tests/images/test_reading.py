"""renderer/images without HTTP or GL: headers read before decoding, layouts from the
dimensions, linear values from each format (files written by OpenCV / the OpenEXR package,
expected values computed here)."""

from __future__ import annotations

import io

import cv2
import numpy as np
import OpenEXR
import pytest

from renderer.images import ImageError, ImageLimits, detect_layout, probe_header, read_environment


def exr(channels: dict[str, np.ndarray]) -> bytes:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    out = io.BytesIO()
    with OpenEXR.File(header, channels) as f:
        f.write(out)
    return out.getvalue()


def encoded(ext: str, img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(ext, img)
    assert ok
    return buf.tobytes()


@pytest.mark.parametrize(
    ("w", "h", "layout", "n"),
    [
        (64, 32, "equirect", 32),
        (4, 2, "equirect", 2),
        (64, 48, "cross-horizontal", 16),
        (48, 64, "cross-vertical", 16),
        (96, 16, "strip-horizontal", 16),
        (16, 96, "strip-vertical", 16),
    ],
)
def test_layout_from_dimensions(w: int, h: int, layout: str, n: int) -> None:
    assert detect_layout(w, h) == (layout, n)


@pytest.mark.parametrize(("w", "h"), [(10, 30), (2, 1), (4, 3), (64, 47), (17, 17), (66, 49)])
def test_no_layout(w: int, h: int) -> None:
    with pytest.raises(ImageError):
        detect_layout(w, h)


def test_exr_half_and_float_and_grey_read_as_linear() -> None:
    rgb = np.random.default_rng(1).random((8, 16, 3)).astype(np.float32) * 40.0
    for dtype in (np.float32, np.float16):
        env = read_environment(exr({"RGB": rgb.astype(dtype)}))
        assert env.header.format == "exr" and env.layout == "equirect"
        assert np.allclose(env.pixels, rgb.astype(dtype).astype(np.float32), rtol=1e-6)
    # contiguous: the writer ignores strides
    grey = read_environment(exr({"Y": np.ascontiguousarray(rgb[..., 0])}))
    assert np.allclose(grey.pixels, rgb[..., :1].repeat(3, axis=2))


def test_png_is_srgb_decoded_and_hdr_is_linear() -> None:
    rng = np.random.default_rng(2)
    v16 = rng.integers(0, 65536, (8, 16, 3), dtype=np.uint16)
    env = read_environment(encoded(".png", v16[..., ::-1]))  # OpenCV writes BGR
    s = v16 / 65535.0
    linear = np.where(s <= 0.04045, s / 12.92, ((s + 0.055) / 1.055) ** 2.4)
    assert env.header.bit_depth == 16 and np.allclose(env.pixels, linear, atol=1e-6)
    v8 = rng.integers(0, 256, (8, 16, 3), dtype=np.uint8)
    env = read_environment(encoded(".png", v8[..., ::-1]))
    s = v8 / 255.0
    linear = np.where(s <= 0.04045, s / 12.92, ((s + 0.055) / 1.055) ** 2.4)
    assert env.header.bit_depth == 8 and np.allclose(env.pixels, linear, atol=1e-6)
    hdr = rng.random((8, 16, 3)).astype(np.float32) * 100
    env = read_environment(encoded(".hdr", hdr[..., ::-1]))
    # RGBE: 8 mantissa bits under the exponent of the pixel's largest channel
    step = hdr.max(axis=2, keepdims=True) / 128
    assert np.all(np.abs(env.pixels - hdr) <= step)


def test_cross_is_unlaid_into_faces_in_our_order() -> None:
    n = 4
    img = np.zeros((3 * n, 4 * n, 3), np.float32)
    # middle row -X, +Z, +X, -Z; +Y above +Z; -Y below it (README Conventions)
    cells = {0: (1, 2), 1: (1, 0), 2: (0, 1), 3: (2, 1), 4: (1, 1), 5: (1, 3)}
    for face, (r, c) in cells.items():
        img[r * n : (r + 1) * n, c * n : (c + 1) * n] = face + 1
    env = read_environment(exr({"RGB": img}))
    assert env.layout == "cross-horizontal" and env.pixels.shape == (6, n, n, 3)
    assert [float(env.pixels[f].mean()) for f in range(6)] == [1, 2, 3, 4, 5, 6]


def test_nan_and_limits() -> None:
    rgb = np.ones((8, 16, 3), np.float32)
    rgb[3, 4, 1] = np.nan
    with pytest.raises(ImageError, match="NaN"):
        read_environment(exr({"RGB": rgb}))
    big = exr({"RGB": np.ones((64, 128, 3), np.float32)})
    assert probe_header(big).pixels == 64 * 128
    with pytest.raises(ImageError, match="CUBEPROBE_MAX_IMAGE_PIXELS"):
        read_environment(big, ImageLimits(max_pixels=64 * 128 - 1))
    with pytest.raises(ImageError, match="at most 64"):
        read_environment(big, ImageLimits(max_side=64))


def test_radiance_header_variants() -> None:
    hdr = encoded(".hdr", np.ones((4, 8, 3), np.float32))
    assert probe_header(hdr).width == 8
    odd = hdr.replace(b"FORMAT=32-bit_rle_rgbe", b"FORMAT=32-bit_rle_xyze")
    with pytest.raises(ImageError, match="xyze"):
        probe_header(odd)
    with pytest.raises(ImageError, match="magic"):
        probe_header(b"P6\n8 4\n255\n")


def test_tiled_exr() -> None:
    rgb = np.random.default_rng(3).random((16, 32, 3)).astype(np.float32)
    tiles = OpenEXR.TileDescription()
    tiles.xSize = tiles.ySize = 8
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.tiledimage, "tiles": tiles}
    out = io.BytesIO()
    with OpenEXR.File(header, {"RGB": rgb}) as f:
        f.write(out)
    assert np.array_equal(read_environment(out.getvalue()).pixels, rgb)
