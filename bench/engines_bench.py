"""DDS cube maps (issue 15): encode time of the DDS container (left-handed faces, BGRA for
rgba8) against the KTX2 container writing the same levels, N = 64..1024 with full mip
chains. Encoding does not depend on the texel values, so the levels are noise."""

from __future__ import annotations

from functools import partial

import numpy as np

from renderer.encode.dds import Pixel, encode_dds
from renderer.encode.ktx2 import encode_ktx2

from .render_bench import best_ms

SIZES = (64, 256, 1024)
PIXELS: tuple[Pixel, ...] = ("rgba8", "rgba16f")


def levels_for(size: int, pixel: str) -> list[np.ndarray]:
    rng = np.random.default_rng(size)
    dtype = np.uint8 if pixel == "rgba8" else np.dtype("<f2")
    sizes = [max(1, size >> i) for i in range(size.bit_length())]
    return [(rng.random((6, n, n, 4)) * 200).astype(dtype) for n in sizes]


def run(quick: bool = False, sizes: tuple[int, ...] = SIZES) -> str:
    repeat = 2 if quick else 7
    lines = [f"{'N':>5} {'pixel':>8} {'MB':>7} {'dds ms':>8} {'ktx2 ms':>8} {'dds/ktx2':>9}"]
    for size in sizes:
        for pixel in PIXELS:
            levels = levels_for(size, pixel)
            dds = best_ms(partial(encode_dds, levels, pixel=pixel, left_handed=True), repeat)
            ktx2 = partial(encode_ktx2, levels, pixel=pixel, supercompression="none", seam="fov")
            ktx = best_ms(ktx2, repeat)
            mb = sum(level.nbytes for level in levels) / 1e6
            ratio = dds / max(ktx, 1e-6)
            lines.append(f"{size:>5} {pixel:>8} {mb:>7.1f} {dds:>8.1f} {ktx:>8.1f} {ratio:>9.2f}")
    return "\n".join(lines)
