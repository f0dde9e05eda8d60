"""Builds renderer/sky/hosek_rgb.npz from the published Hosek-Wilkie data (run once by hand).

Sources, both in github.com/mitsuba-renderer/mitsuba-data (BSD-3-Clause, Hosek & Wilkie
2012-2013; the licence is copied to renderer/sky/LICENSE-hosek-wilkie):
- sunsky/generation/src/ArHosekSkyModelData_RGB.h: the authors' RGB sky dataset
  (9 parameters and a radiance scale per channel, albedo 0/1, turbidity 1..10, 6 Bezier
  control points over elevation);
- sunsky/output/sunsky_datasets.bin, field sun_rad_rgb: the authors' spectral solar
  radiance (Hosek & Wilkie 2013) with limb darkening, taken to linear Rec.709 RGB by
  Mitsuba's generator (sunsky/generation/src/main.cpp):
  [turbidity 10][45 elevation segments][3 channels][4 polynomial terms][6 limb terms].

    python tools/hosek_data.py ArHosekSkyModelData_RGB.h sunsky_datasets.bin
"""

from __future__ import annotations

import re
import struct
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent.parent / "renderer" / "sky" / "hosek_rgb.npz"
_DTYPES = {11: np.float64}  # the type code the file uses (8-byte floats, by its offsets)


def c_array(text: str, name: str) -> np.ndarray:
    body = re.search(rf"double {name}\[\]\s*=\s*\{{(.*?)\}};", text, re.S)
    assert body is not None, name
    body_text = re.sub(r"//[^\n]*", "", body.group(1))
    return np.array([float(v) for v in body_text.replace(",", " ").split()])


def tensor_field(data: bytes, wanted: str) -> np.ndarray:
    """One field of a Mitsuba tensor file: 'tensor_file\\0', u16 version, u32 count, then
    per field u16 name length, name, u16 ndim, u8 dtype, u64 offset, ndim x u64 shape."""
    assert data[:12] == b"tensor_file\0"
    pos = 14
    (count,) = struct.unpack_from("<I", data, pos)
    pos += 4
    for _ in range(count):
        (n,) = struct.unpack_from("<H", data, pos)
        name = data[pos + 2 : pos + 2 + n].decode()
        pos += 2 + n
        ndim, dtype, offset = struct.unpack_from("<HBQ", data, pos)
        pos += 11
        shape = struct.unpack_from(f"<{ndim}Q", data, pos)
        pos += 8 * ndim
        if name == wanted:
            dt = np.dtype(_DTYPES[dtype])
            size = int(np.prod(shape))
            return np.frombuffer(data, dt, size, offset).reshape(shape).astype(np.float64)
    raise KeyError(wanted)


def main(header: str, tensors: str) -> None:
    text = Path(header).read_text()
    params = np.stack([c_array(text, f"datasetRGB{c}") for c in (1, 2, 3)])
    rad = np.stack([c_array(text, f"datasetRGBRad{c}") for c in (1, 2, 3)])
    sun = tensor_field(Path(tensors).read_bytes(), "sun_rad_rgb")
    np.savez_compressed(
        OUT,
        sky_params=params.reshape(3, 2, 10, 6, 9),
        sky_radiance=rad.reshape(3, 2, 10, 6),
        sun_radiance=sun.reshape(10, 45, 3, 4, 6),
    )
    print(OUT, OUT.stat().st_size)


if __name__ == "__main__":
    main(*sys.argv[1:3])
