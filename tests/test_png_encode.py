"""The hand-written PNG encoder: independent readers, chunk structure, determinism."""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
import png  # pypng: pure-Python reader, independent of zlib-backed C decoders' leniency
import pytest
from PIL import Image

from renderer.encode import png_encode
from renderer.encode.png_encode import adler32_combine, encode_png

SIGNATURE = b"\x89PNG\r\n\x1a\n"


def walk_chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    """(type, payload) of every chunk; asserts lengths and CRCs and that nothing trails IEND."""
    assert data[:8] == SIGNATURE
    pos, chunks = 8, []
    while pos < len(data):
        assert pos + 12 <= len(data), "truncated chunk header"
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        payload = data[pos + 8 : pos + 8 + length]
        assert len(payload) == length, "truncated chunk payload"
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert crc == zlib.crc32(kind + payload), f"bad CRC in {kind!r}"
        chunks.append((kind, payload))
        pos += 12 + length
    assert chunks[-1] == (b"IEND", b"")
    return chunks


def unfilter(filtered: bytes, width: int, height: int) -> np.ndarray:
    """Reference PNG unfiltering (all five filter types), slow and obvious."""
    stride = width * 4
    assert len(filtered) == height * (stride + 1)
    rows = np.frombuffer(filtered, dtype=np.uint8).reshape(height, stride + 1).astype(np.int64)
    out = np.zeros((height, stride), dtype=np.int64)
    for y in range(height):
        kind, line = rows[y, 0], rows[y, 1:]
        up = out[y - 1] if y else np.zeros(stride, dtype=np.int64)
        for x in range(stride):
            a = out[y, x - 4] if x >= 4 else 0
            b = up[x]
            c = up[x - 4] if x >= 4 else 0
            if kind == 0:
                pred = 0
            elif kind == 1:
                pred = a
            elif kind == 2:
                pred = b
            elif kind == 3:
                pred = (a + b) // 2
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            else:
                raise AssertionError(f"invalid filter type {kind}")
            out[y, x] = (line[x] + pred) % 256
    return out.astype(np.uint8).reshape(height, width, 4)


def read_pillow(data: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(data)) as im:
        assert im.mode == "RGBA"
        return np.asarray(im).copy()


def read_pypng(data: bytes) -> np.ndarray:
    width, height, rows, info = png.Reader(bytes=data).read()
    assert info["bitdepth"] == 8 and info["alpha"] and not info["greyscale"]
    flat = np.array([np.frombuffer(bytes(r), dtype=np.uint8) for r in rows])
    return flat.reshape(height, width, 4)


def random_image(h: int, w: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)


def smooth_with_holes(h: int, w: int) -> np.ndarray:
    """Gradients (where filters matter) with transparent all-zero blocks (where runs matter)."""
    y, x = np.mgrid[0:h, 0:w]
    img = np.empty((h, w, 4), dtype=np.uint8)
    img[..., 0] = (x * 255 // max(w - 1, 1)).astype(np.uint8)
    img[..., 1] = (y * 255 // max(h - 1, 1)).astype(np.uint8)
    img[..., 2] = ((x + y) % 256).astype(np.uint8)
    img[..., 3] = 255
    img[: h // 3, : w // 4] = 0
    img[h // 2 :, w // 2 :] = 0
    return img


@pytest.fixture
def small_pieces(monkeypatch: pytest.MonkeyPatch) -> None:
    # Force many pieces on small images so the threaded, multi-piece path gets checked by the
    # slow pure-Python reader too.
    monkeypatch.setattr(png_encode, "PIECE_BYTES", 1000)


SHAPES = [(1, 1), (3, 5), (5, 3), (2, 257), (17, 257), (64, 64), (40, 130)]


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("filt", ["none", "sub", "up"])
def test_round_trip_random(shape: tuple[int, int], filt: str, small_pieces: None) -> None:
    img = random_image(*shape)
    data = encode_png(img, filt=filt)  # type: ignore[arg-type]
    assert np.array_equal(read_pillow(data), img)
    assert np.array_equal(read_pypng(data), img)


@pytest.mark.parametrize("shape", [(48, 64), (33, 257), (7, 300)])
def test_round_trip_empty_regions(shape: tuple[int, int], small_pieces: None) -> None:
    img = smooth_with_holes(*shape)
    data = encode_png(img)
    assert np.array_equal(read_pillow(data), img)
    assert np.array_equal(read_pypng(data), img)


@pytest.mark.parametrize(
    ("backend", "level"),
    [("isal", 0), ("isal", 1), ("isal", 2), ("isal", 3), ("zlib", 1), ("zlib", 6), ("zlib", 9)],
)
def test_backends_and_levels_decode(backend: str, level: int, small_pieces: None) -> None:
    img = smooth_with_holes(40, 70)
    img[5:9, 10:50] = random_image(4, 40, seed=3)
    data = encode_png(img, level=level, backend=backend)  # type: ignore[arg-type]
    assert np.array_equal(read_pillow(data), img)
    assert np.array_equal(read_pypng(data), img)


def test_large_image_pillow_multi_piece() -> None:
    # Default piece size, several MB: many threaded pieces and combined adler32.
    img = smooth_with_holes(700, 1100)
    img[100:300, 200:900] = random_image(200, 700, seed=5)
    data = encode_png(img)
    assert np.array_equal(read_pillow(data), img)
    chunks = walk_chunks(data)
    stream = b"".join(p for k, p in chunks if k == b"IDAT")
    assert len(zlib.decompress(stream)) == 700 * (1100 * 4 + 1)


@pytest.mark.parametrize("shape", [(1, 1), (3, 5), (9, 257), (31, 40)])
def test_chunk_structure_and_filtered_stream(shape: tuple[int, int], small_pieces: None) -> None:
    h, w = shape
    img = random_image(h, w, seed=h * w)
    img[: h // 2, : w // 2] = 0
    data = encode_png(img)
    chunks = walk_chunks(data)
    kinds = [k for k, _ in chunks]
    assert kinds[0] == b"IHDR" and kinds[-1] == b"IEND"
    assert set(kinds[1:-1]) == {b"IDAT"}
    assert struct.unpack(">IIBBBBB", chunks[0][1]) == (w, h, 8, 6, 0, 0, 0)
    stream = b"".join(p for k, p in chunks if k == b"IDAT")
    filtered = zlib.decompress(stream)  # also verifies the header and the combined adler32
    assert len(filtered) == h * (4 * w + 1)
    assert np.array_equal(unfilter(filtered, w, h), img)


def test_deterministic_across_runs_and_thread_counts(monkeypatch: pytest.MonkeyPatch) -> None:
    img = smooth_with_holes(300, 500)
    img[50:120, 60:400] = random_image(70, 340, seed=9)
    monkeypatch.setattr(png_encode, "PIECE_BYTES", 20_000)
    first = encode_png(img)
    assert all(encode_png(img) == first for _ in range(5))
    # Output must not depend on how many workers there are (pieces are fixed by the shape).
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=1) as one, ThreadPoolExecutor(max_workers=7) as seven:
        for pool in (one, seven):
            monkeypatch.setattr(png_encode, "_pool", pool)
            assert encode_png(img) == first


def test_non_contiguous_input() -> None:
    base = random_image(20, 30, seed=2)
    view = base[::2, ::3]
    assert np.array_equal(read_pillow(encode_png(view)), view)


def test_empty_regions_are_cheap() -> None:
    # A wholly transparent image: measured ~235:1 (deflate's ceiling is ~1000:1; the filter
    # byte at each row start breaks the zero runs). Stored or level-0 output is ~100:1 or worse.
    empty = np.zeros((1024, 2048, 4), dtype=np.uint8)
    assert len(encode_png(empty)) < empty.nbytes // 200
    # In a cross half the area is empty; it should cost little more than the six faces alone.
    from renderer.conventions import face_directions
    from renderer.encode.layouts import cross_horizontal, strip_horizontal
    from renderer.encode.srgb import linear_to_srgb8

    n = 128
    faces = np.full((6, n, n, 4), 255, dtype=np.uint8)
    faces[..., :3] = linear_to_srgb8(0.5 * face_directions(n, "fov") + 0.5)
    # A different noisy patch per face, so no layout gains from repeats between faces.
    faces[:, 40:60, 30:90] = np.random.default_rng(8).integers(0, 256, (6, 20, 60, 4), np.uint8)
    cross = len(encode_png(cross_horizontal(faces)))  # measured 107 kB
    strip = len(encode_png(strip_horizontal(faces)))  # measured 104 kB, no empty cells
    assert cross < 1.06 * strip


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((4, 4, 3), np.uint8),
        np.zeros((4, 4, 4), np.uint16),
        np.zeros((0, 4, 4), np.uint8),
        np.zeros((16,), np.uint8),
    ],
)
def test_rejects_bad_input(bad: np.ndarray) -> None:
    with pytest.raises(ValueError):
        encode_png(bad)


def test_adler32_combine() -> None:
    rng = np.random.default_rng(4)
    data = rng.integers(0, 256, 200_000, dtype=np.uint8).tobytes()
    for cut in (0, 1, 5551, 65521, 65522, 199_999, 200_000):
        a, b = data[:cut], data[cut:]
        assert adler32_combine(zlib.adler32(a), zlib.adler32(b), len(b)) == zlib.adler32(data)
