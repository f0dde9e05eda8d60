"""KTX2 encoder: checked by ktx-parse under Node, by byte-level parsing here, and by our reader.

ktx-parse is the independent reader: if `node` or node_modules is missing these tests fail
(run `make test-deps`, or `npm install` in the repository root) rather than skip.
"""

from __future__ import annotations

import base64
import json
import math
import shutil
import struct
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zstandard

from renderer.conventions import CONVENTIONS_VERSION, level_sizes
from renderer.encode.ktx2 import decode_ktx2, encode_ktx2

ROOT = Path(__file__).resolve().parents[1]
DUMP = ROOT / "tests" / "js" / "ktx_dump.mjs"
IDENTIFIER = bytes([0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A])
SIZES = [1, 2, 3, 8, 64]
PIXELS = ["rgba8", "rgba16f"]
SCHEMES = ["none", "zstd"]
TEXEL = {"rgba8": 4, "rgba16f": 8}


def writer_version() -> str:
    try:
        return metadata.version("cubeprobe")
    except metadata.PackageNotFoundError:
        return "0"


# --- inputs -------------------------------------------------------------------------------


def make_levels(size: int, mipmaps: bool, pixel: str, kind: str, seed: int = 0) -> list:
    """Cube levels; "pattern" texels encode (row, col, face, level) so any reordering shows."""
    rng = np.random.default_rng(seed)
    out = []
    for level, n in enumerate(level_sizes(size, mipmaps)):
        shape = (6, n, n, 4)
        if kind == "random":
            if pixel == "rgba8":
                out.append(rng.integers(0, 256, shape, dtype=np.uint8))
            else:  # every 16-bit pattern, NaNs and infinities included: bytes must pass through
                out.append(rng.integers(0, 1 << 16, shape, dtype=np.uint16).view(np.float16))
            continue
        f, r, c = np.meshgrid(np.arange(6), np.arange(n), np.arange(n), indexing="ij")
        if pixel == "rgba8":
            texel = [r, c, f * 16 + level, 255 - f]
            out.append(np.stack(texel, axis=-1).astype(np.uint8))
        else:
            texel = [r, c, f + level / 8, -(f + 1.0)]
            out.append(np.stack(texel, axis=-1).astype(np.float16))
    return out


def le_bytes(level: np.ndarray) -> bytes:
    return level.astype(level.dtype.newbyteorder("<"), copy=False).tobytes()


# --- independent reader: ktx-parse under Node ----------------------------------------------


def node_binary() -> str:
    node = shutil.which("node")
    if node is None:
        pytest.fail("`node` is not on PATH; ktx-parse checks need Node.js (run `make test-deps`)")
    for package in ("ktx-parse", "fzstd"):
        if not (ROOT / "node_modules" / package / "package.json").is_file():
            pytest.fail(f"node_modules/{package} is missing; run `npm install` in {ROOT}")
    return node


def ktx_parse(path: Path) -> dict[str, Any]:
    proc = subprocess.run(
        [node_binary(), str(DUMP), str(path)], capture_output=True, text=True, timeout=120
    )
    if proc.returncode != 0:
        pytest.fail(f"ktx-parse could not read {path.name}:\n{proc.stderr}")
    return json.loads(proc.stdout)


# --- byte-level structure, parsed here without decode_ktx2 ---------------------------------


def align(offset: int, alignment: int) -> int:
    return (offset + alignment - 1) // alignment * alignment


def check_structure(data: bytes, levels: list, pixel: str, scheme: str) -> None:
    texel = TEXEL[pixel]
    assert data[:12] == IDENTIFIER
    header = struct.unpack_from("<9I4I2Q", data, 12)
    vk, type_size, width, height, depth, layers, faces, count, sc = header[:9]
    dfd_off, dfd_len, kvd_off, kvd_len, sgd_off, sgd_len = header[9:]
    assert (vk, type_size) == ((43, 1) if pixel == "rgba8" else (97, 2))
    assert (width, height, depth, layers, faces) == (levels[0].shape[1],) * 2 + (0, 0, 6)
    assert (count, sc) == (len(levels), {"none": 0, "zstd": 2}[scheme])

    # The DFD follows the level index directly and the KVD follows the DFD directly.
    assert dfd_off == 80 + 24 * count
    (dfd_total,) = struct.unpack_from("<I", data, dfd_off)
    assert dfd_total == dfd_len == kvd_off - dfd_off == 4 + 24 + 16 * 4
    word0, word1 = struct.unpack_from("<II", data, dfd_off + 4)
    assert word0 == 0  # vendorId KHRONOS, descriptorType BASICFORMAT
    assert (word1 & 0xFFFF, word1 >> 16) == (2, 24 + 16 * 4)  # versionNumber, blockSize
    transfer = 2 if pixel == "rgba8" else 1
    assert tuple(data[dfd_off + 12 : dfd_off + 16]) == (1, 1, transfer, 0)
    assert tuple(data[dfd_off + 16 : dfd_off + 20]) == (0, 0, 0, 0)
    assert tuple(data[dfd_off + 20 : dfd_off + 28]) == (texel,) + (0,) * 7
    for i, channel in enumerate((0, 1, 2, 15)):
        sample = struct.unpack_from("<HBB4BII", data, dfd_off + 28 + 16 * i)
        bits = 8 * type_size
        if pixel == "rgba8":
            qualifiers, bounds = (0x10 if channel == 15 else 0), (0, 255)
        else:
            qualifiers, bounds = 0xC0, (0xBF800000, 0x3F800000)
        assert sample == (i * bits, bits - 1, channel | qualifiers, 0, 0, 0, 0, *bounds)

    keys = []
    pos = kvd_off
    while pos < kvd_off + kvd_len:
        (length,) = struct.unpack_from("<I", data, pos)
        keys.append(data[pos + 4 : pos + 4 + length].split(b"\0", 1)[0])
        padded = align(pos + 4 + length, 4)
        assert data[pos + 4 + length : padded] == bytes(padded - pos - 4 - length)
        pos = padded
    assert pos == kvd_off + kvd_len
    assert keys == sorted(keys) and len(set(keys)) == len(keys)
    assert (sgd_off, sgd_len) == (0, 0)

    index = [struct.unpack_from("<3Q", data, 80 + 24 * i) for i in range(count)]
    offsets = [entry[0] for entry in index]
    # Index lists level 0 first; storage is smallest first, so offsets fall with level.
    assert offsets == sorted(offsets, reverse=True) and len(set(offsets)) == count
    alignment = math.lcm(texel, 4) if scheme == "none" else 1
    end = kvd_off + kvd_len
    for i in reversed(range(count)):
        offset, length, raw_length = index[i]
        n = levels[i].shape[1]
        assert raw_length == 6 * n * n * texel
        assert offset % alignment == 0
        assert offset == align(end, alignment), "only mipPadding may separate levels"
        assert data[end:offset] == bytes(offset - end)
        chunk = data[offset : offset + length]
        if scheme == "none":
            assert length == raw_length
            assert chunk == le_bytes(levels[i])
        else:
            assert zstandard.get_frame_parameters(chunk).content_size == raw_length
            inflater = zstandard.ZstdDecompressor().decompressobj()
            inflated = inflater.decompress(chunk)
            # One frame ends exactly at the end of the level: exactly one frame per level.
            assert inflater.eof and inflater.unused_data == b""
            assert inflated == le_bytes(levels[i])
        end = offset + length
    assert len(data) == end == index[0][0] + index[0][1]


# --- tests ---------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["pattern", "random"])
@pytest.mark.parametrize("mipmaps", [False, True], ids=["base", "mips"])
@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("pixel", PIXELS)
@pytest.mark.parametrize("size", SIZES)
def test_ktx_parse_reads_what_we_wrote(
    tmp_path: Path, size: int, pixel: str, scheme: str, mipmaps: bool, kind: str
) -> None:
    levels = make_levels(size, mipmaps, pixel, kind, seed=size)
    seam = "fov" if size >= 2 else "none"
    data = encode_ktx2(levels, pixel=pixel, supercompression=scheme, seam=seam)
    path = tmp_path / "probe.ktx2"
    path.write_bytes(data)
    check_structure(data, levels, pixel, scheme)

    got = ktx_parse(path)
    texel = TEXEL[pixel]
    assert {k: got[k] for k in ("vkFormat", "typeSize")} == (
        {"vkFormat": 43, "typeSize": 1} if pixel == "rgba8" else {"vkFormat": 97, "typeSize": 2}
    )
    assert (got["pixelWidth"], got["pixelHeight"], got["pixelDepth"]) == (size, size, 0)
    assert (got["layerCount"], got["faceCount"], got["levelCount"]) == (0, 6, len(levels))
    assert got["supercompressionScheme"] == {"none": 0, "zstd": 2}[scheme]

    (dfd,) = got["dfd"]
    assert (dfd["vendorId"], dfd["descriptorType"], dfd["versionNumber"]) == (0, 0, 2)
    assert (dfd["colorModel"], dfd["colorPrimaries"], dfd["flags"]) == (1, 1, 0)
    assert dfd["transferFunction"] == (2 if pixel == "rgba8" else 1)
    assert dfd["texelBlockDimension"] == [0, 0, 0, 0]
    assert dfd["bytesPlane"] == [texel] + [0] * 7
    bits = 8 * texel // 4
    for i, (sample, channel) in enumerate(zip(dfd["samples"], (0, 1, 2, 15), strict=True)):
        assert (sample["bitOffset"], sample["bitLength"]) == (i * bits, bits - 1)
        assert sample["channelType"] == channel
        assert sample["samplePosition"] == [0, 0, 0, 0]
        if pixel == "rgba8":
            assert sample["qualifiers"] == (0x10 if channel == 15 else 0)  # alpha is linear
            assert (sample["lower"], sample["upper"]) == (0, 255)
        else:
            assert sample["qualifiers"] == 0x80 | 0x40  # FLOAT | SIGNED
            assert (sample["lower"], sample["upper"]) == (0xBF800000, 0x3F800000)
    assert len(dfd["samples"]) == 4

    keys = [entry["key"] for entry in got["keyValue"]]
    values = {entry["key"]: entry["value"] for entry in got["keyValue"]}
    assert keys == sorted(keys, key=str.encode)
    assert values["KTXwriter"] == f"cubeprobe {writer_version()}"
    assert values["KTXorientation"] == "rd"  # the README promises the key, not just the default
    assert {k for k in keys if k.lower().startswith("ktx")} <= {"KTXwriter", "KTXorientation"}
    seam_info = json.loads(values["cubeprobe.seam"])
    assert seam_info["mode"] == seam
    assert seam_info["conventions"] == CONVENTIONS_VERSION

    assert len(got["levels"]) == len(levels)
    for i, (level, array) in enumerate(zip(got["levels"], levels, strict=True)):
        n = array.shape[1]
        assert level["uncompressedByteLength"] == level["inflatedByteLength"] == 6 * n * n * texel
        if scheme == "none":
            assert level["byteLength"] == level["uncompressedByteLength"]
        raw = base64.b64decode(level["data"])
        face_bytes = n * n * texel
        for face in range(6):
            assert raw[face * face_bytes : (face + 1) * face_bytes] == le_bytes(array[face]), (
                f"level {i} face {face} differs"
            )
        if kind == "pattern":
            # Read texels at their KTX2 byte offsets: face-major, row 0 (top) first, no flip.
            view = np.frombuffer(raw, dtype=array.dtype.newbyteorder("<"))
            for face, row, col in [(0, 0, 0), (5, n - 1, 0), (2, 0, n - 1), (3, n - 1, n - 1)]:
                start = ((face * n + row) * n + col) * 4
                texel_values = view[start : start + 4].tolist()
                if pixel == "rgba8":
                    assert texel_values == [row, col, face * 16 + i, 255 - face]
                else:
                    assert texel_values == [row, col, face + i / 8, -(face + 1.0)]


@pytest.mark.parametrize("seam", ["fov", "none"])
@pytest.mark.parametrize("pixel", PIXELS)
def test_seam_key(tmp_path: Path, pixel: str, seam: str) -> None:
    levels = make_levels(8, True, pixel, "pattern")
    path = tmp_path / "probe.ktx2"
    path.write_bytes(encode_ktx2(levels, pixel=pixel, supercompression="zstd", seam=seam))
    values = {entry["key"]: entry["value"] for entry in ktx_parse(path)["keyValue"]}
    info = json.loads(values["cubeprobe.seam"])
    expected = "(N_L-1)/N_L" if seam == "fov" else "1"
    assert info == {"mode": seam, "lookupScale": expected, "conventions": CONVENTIONS_VERSION}
    assert len(values["cubeprobe.seam"]) < 128  # short enough to read in a hex dump


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("pixel", PIXELS)
def test_deterministic(pixel: str, scheme: str) -> None:
    levels = make_levels(64, True, pixel, "random", seed=7)
    first = encode_ktx2(levels, pixel=pixel, supercompression=scheme, seam="fov")
    again = encode_ktx2(
        [level.copy() for level in levels], pixel=pixel, supercompression=scheme, seam="fov"
    )
    assert first == again
    # Memory layout and byte order of the input must not leak into the file.
    other = [np.asfortranarray(level) for level in levels]
    if pixel == "rgba16f":
        other = [level.astype(">f2") for level in other]
    assert encode_ktx2(other, pixel=pixel, supercompression=scheme, seam="fov") == first


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("pixel", PIXELS)
def test_decode_round_trip(pixel: str, scheme: str) -> None:
    levels = make_levels(8, True, pixel, "random", seed=3)
    out = decode_ktx2(encode_ktx2(levels, pixel=pixel, supercompression=scheme, seam="fov"))
    assert (out["pixel"], out["supercompression"], out["levelCount"]) == (pixel, scheme, 4)
    assert out["seam"]["mode"] == "fov"
    assert [le_bytes(a) for a in out["levels"]] == [le_bytes(a) for a in levels]


def test_structure_check_catches_corruption() -> None:
    """The byte-level checker above must be able to fail."""
    levels = make_levels(8, True, "rgba16f", "pattern")
    good = encode_ktx2(levels, pixel="rgba16f", supercompression="none", seam="fov")
    check_structure(good, levels, "rgba16f", "none")

    flipped = bytearray(good)
    flipped[-1] ^= 0xFF  # last byte of level 0 data
    with pytest.raises(AssertionError):
        check_structure(bytes(flipped), levels, "rgba16f", "none")

    misaligned = bytearray(good)
    (offset,) = struct.unpack_from("<Q", good, 80)
    struct.pack_into("<Q", misaligned, 80, offset + 4)  # level 0 no longer 8-aligned
    with pytest.raises(AssertionError):
        check_structure(bytes(misaligned), levels, "rgba16f", "none")


@pytest.mark.parametrize(
    "levels, pixel",
    [
        ([], "rgba8"),
        ([np.zeros((5, 4, 4, 4), np.uint8)], "rgba8"),  # five faces
        ([np.zeros((6, 4, 4, 4), np.float32)], "rgba16f"),  # would silently lose precision
        ([np.zeros((6, 4, 4, 4), np.float16)], "rgba8"),
        ([np.zeros((6, 4, 4, 4), np.uint8), np.zeros((6, 3, 3, 4), np.uint8)], "rgba8"),
        ([np.zeros((6, 2, 2, 4), np.uint8), *[np.zeros((6, 1, 1, 4), np.uint8)] * 2], "rgba8"),
    ],
    ids=["empty", "faces", "float32", "dtype", "level-size", "too-many-levels"],
)
def test_rejects_bad_input(levels: list, pixel: str) -> None:
    with pytest.raises(ValueError):
        encode_ktx2(levels, pixel=pixel, supercompression="none", seam="none")
