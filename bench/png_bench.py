"""PNG encoder choices: filter, deflate backend and level against Pillow on the same image.

`python -m bench.png_bench` prints the table behind the defaults in renderer/encode/png_encode.py.
"""

from __future__ import annotations

import io
import time
from collections.abc import Callable
from functools import partial

import numpy as np
from PIL import Image

from renderer.conventions import face_directions
from renderer.encode.layouts import cross_horizontal
from renderer.encode.png_encode import PIECE_BYTES, Backend, _executor, encode_png
from renderer.encode.srgb import linear_to_srgb8


def _bench_faces(n: int) -> np.ndarray:
    """A rendered-looking probe: gradient sky with a sun, fogged checker ground, lit spheres."""

    d = face_directions(n, "fov")
    sun = np.array([0.4, 0.6, -0.7]) / np.linalg.norm([0.4, 0.6, -0.7])
    t = np.clip(d[..., 1:2], 0.0, 1.0)
    col = np.array([0.85, 0.9, 1.0]) * (1 - t) + np.array([0.15, 0.35, 0.9]) * t
    col = col + np.array([8.0, 7.0, 5.0]) * np.clip(d @ sun, 0, 1)[..., None] ** 256
    below = d[..., 1] < -1e-6
    dist = np.where(below, -1.5 / np.where(below, d[..., 1], -1.0), np.inf)
    p = d * np.where(below, dist, 0.0)[..., None]
    checker = (np.floor(p[..., 0]) + np.floor(p[..., 2])) % 2
    ground = np.where(checker[..., None] > 0, 0.6, 0.15) * np.array([1.0, 0.95, 0.9]) * 0.74
    fog = np.exp(-np.minimum(dist, 1e3) / 25)[..., None]
    col = np.where(below[..., None], ground * fog + col * (1 - fog), col)
    hit = dist
    spheres = [
        ((0, 0, -4), 1.0, (0.8, 0.2, 0.2)),
        ((3, -0.5, 1), 1.0, (0.2, 0.7, 0.3)),
        ((-2.5, 0.5, -1.5), 0.7, (0.9, 0.9, 0.9)),
        ((0, 2.5, 3), 1.2, (0.2, 0.3, 0.8)),
    ]
    for centre, radius, albedo in spheres:
        c = np.array(centre, dtype=np.float64)
        b = d @ c
        disc = b * b - (c @ c - radius * radius)
        ts = np.where(disc > 0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
        ok = (ts > 0) & (ts < hit)
        nrm = (d * np.where(ok, ts, 0.0)[..., None] - c) / radius
        lam = np.clip(nrm @ sun, 0, 1)[..., None]
        refl = d - 2 * (d * nrm).sum(-1, keepdims=True) * nrm
        spec = np.clip(refl @ sun, 0, 1)[..., None] ** 40
        shade = np.array(albedo) * (0.05 + 0.9 * lam) + 0.5 * spec
        col = np.where(ok[..., None], shade, col)
        hit = np.where(ok, ts, hit)
    out = np.empty((*d.shape[:-1], 4), dtype=np.uint8)
    out[..., :3] = linear_to_srgb8(col)
    out[..., 3] = 255
    return out


def _bench() -> None:  # pragma: no cover - manual measurement tool
    """Print level/filter vs time vs size for 256 and 1024 crosses, and Pillow for reference."""

    from PIL import Image

    def best_ms(fn: Callable[[], object], repeat: int) -> float:
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times) * 1e3

    configs: list[tuple[Backend, int]] = [
        ("isal", 0),
        ("isal", 1),
        ("isal", 2),
        ("isal", 3),
        ("zlib", 1),
        ("zlib", 3),
        ("zlib", 6),
    ]
    print(f"threads: {_executor()._max_workers}, piece: {PIECE_BYTES} B")
    for n in (256, 1024):
        img = cross_horizontal(_bench_faces(n))
        repeat = 7 if n <= 256 else 3
        print(f"\ncross {img.shape[1]}x{img.shape[0]} ({img.nbytes / 1e6:.1f} MB raw)")
        print(f"{'backend':8}{'level':>6}{'filter':>7}{'ms':>9}{'bytes':>11}")
        for filt in ("none", "sub", "up"):
            for backend, level in configs:
                size = len(encode_png(img, level=level, filt=filt, backend=backend))
                encode = partial(encode_png, img, level=level, filt=filt, backend=backend)
                ms = best_ms(encode, repeat)
                print(f"{backend:8}{level:>6}{filt:>7}{ms:>9.1f}{size:>11}")
        pil = Image.fromarray(img)
        for lvl in (6, 1):

            def pil_save(lv: int = lvl, im: Image.Image = pil) -> bytes:
                buf = io.BytesIO()
                im.save(buf, "PNG", compress_level=lv)
                return buf.getvalue()

            tag = "default" if lvl == 6 else "1"
            print(
                f"{'pillow':8}{tag:>6}{'adapt':>7}{best_ms(pil_save, repeat):>9.1f}"
                f"{len(pil_save()):>11}"
            )


if __name__ == "__main__":
    _bench()
