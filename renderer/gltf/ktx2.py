"""KHR_texture_basisu images: KTX2 files with a Basis Universal payload (ETC1S, or UASTC with
or without zstd), transcoded to RGBA8 by opengl_basisu (Binomial's basis_universal)."""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
import opengl_basisu

from .model import GltfError

MAGIC = b"\xabKTX 20\xbb\r\n\x1a\n"
_HEADER = struct.Struct("<9I4I2Q")  # KTX 2.0 section 3: identifier, then these fields


@dataclass(frozen=True)
class Header:
    width: int
    height: int
    orientation: str  # KTXorientation, "rd" (glTF's top-left origin) when absent


def is_ktx2(data: bytes) -> bool:
    return data[:12] == MAGIC


def read_header(data: bytes, where: str) -> Header:
    """The size and orientation, read by hand before the transcoder sees the file: the
    texel limits must apply first, and opengl_basisu does not report
    KTXorientation. A size of 0 is left to the caller's size check, which names it."""
    if not is_ktx2(data):
        raise GltfError(where, "is labelled image/ktx2 but is not a KTX2 file")
    if len(data) < 12 + _HEADER.size:
        raise GltfError(where, f"is a truncated KTX2 file ({len(data)} bytes)")
    _vk, _ts, w, h, depth, layers, faces, _levels, _sc, _do, _dl, kv_off, kv_len, _so, _sl = (
        _HEADER.unpack_from(data, 12)
    )
    if depth > 0 or layers > 1 or faces != 1:
        raise GltfError(
            where,
            f"is a KTX2 {'3D' if depth else 'array' if layers > 1 else 'cube map'} texture; "
            "KHR_texture_basisu images are 2D",
        )
    if kv_off + kv_len > len(data):
        raise GltfError(where, "is a truncated KTX2 file (its key/value data is cut off)")
    return Header(w, h, _orientation(data[kv_off : kv_off + kv_len]))


def _orientation(kvd: bytes) -> str:
    # KTX 2.0 section 3.11: entries of u32 length, key NUL value, padded to 4 bytes.
    at = 0
    while at + 4 <= len(kvd):
        (n,) = struct.unpack_from("<I", kvd, at)
        key, _, value = kvd[at + 4 : at + 4 + n].partition(b"\0")
        if key == b"KTXorientation":
            return value.rstrip(b"\0").decode("ascii", "replace")
        at += 4 + n + (-n % 4)
    return "rd"


def transcode(data: bytes, head: Header, where: str) -> np.ndarray:
    """(H, W, 4) uint8 RGBA of level 0, top row first: as stored, like a PNG's bytes (the
    texture's role decides sRGB or linear, not the DFD's transfer function)."""
    try:
        texture = opengl_basisu.open(data)
        if (texture.width, texture.height) != (head.width, head.height):
            raise GltfError(where, "KTX2 header and Basis payload disagree on the size")
        rgba = np.asarray(texture.transcode(opengl_basisu.Target.RGBA8).data, dtype=np.uint8)
    except GltfError:
        raise
    except Exception as exc:  # BasisuError, UnsupportedError, IndexError from corrupt levels
        raise GltfError(
            where, f"is not a decodable KTX2 / Basis Universal (ETC1S or UASTC) image ({exc})"
        ) from None
    if rgba.shape != (head.height, head.width, 4):
        raise GltfError(where, f"transcoded to {rgba.shape}, not {head.height}x{head.width}")
    # KTXorientation "ru"/"lu"...: rows (or columns) stored in the other direction.
    if head.orientation[1:2] == "u":
        rgba = rgba[::-1]
    if head.orientation[:1] == "l":
        rgba = rgba[:, ::-1]
    return np.ascontiguousarray(rgba)
