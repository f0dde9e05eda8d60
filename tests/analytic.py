"""Reference values computed straight from the conventions, independent of the renderer."""

from __future__ import annotations

import numpy as np

from renderer.conventions import face_directions


def srgb8(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encode, written out here so tests do not lean on renderer.encode.srgb."""
    v = np.clip(linear, 0.0, 1.0)
    enc = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.floor(enc * 255.0 + 0.5).astype(np.int64)


def direction_sky(n: int, seam: str) -> np.ndarray:
    """Linear radiance 0.5*d + 0.5 at every texel centre: (6, n, n, 3)."""
    return 0.5 * face_directions(n, seam) + 0.5


def direction_sky_footprint(n: int, seam: str, sub: int | None = None) -> np.ndarray:
    """Mean of 0.5*d + 0.5 over each texel's footprint, uniform in face coordinates."""
    sub = sub or max(2, min(24, 2048 // n))  # small footprints need few samples
    if seam == "fov":
        h = 2.0 / (n - 1)
        centres = -1.0 + h * np.arange(n)
    else:
        h = 2.0 / n
        centres = -1.0 + h * (np.arange(n) + 0.5)
    offsets = (np.arange(sub) + 0.5) / sub * h - h / 2
    coords = (centres[:, None] + offsets[None, :]).reshape(-1)  # n*sub samples per axis
    from renderer.conventions import FACE_BASIS

    out = np.empty((6, n, n, 3))
    for f, (fwd, right, down) in enumerate(FACE_BASIS):
        d = fwd + coords[None, :, None] * right + coords[:, None, None] * down
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        v = 0.5 * d + 0.5
        out[f] = v.reshape(n, sub, n, sub, 3).mean(axis=(1, 3))
    return out


def equirect_directions(w: int, h: int) -> np.ndarray:
    c = np.arange(w)
    r = np.arange(h)
    phi = 2 * np.pi * (c + 0.5) / w - np.pi
    theta = np.pi / 2 - np.pi * (r + 0.5) / h
    phi, theta = np.meshgrid(phi, theta)
    return np.stack(
        [np.cos(theta) * np.sin(phi), np.sin(theta), -np.cos(theta) * np.cos(phi)], axis=-1
    )


def shared_texels(n: int) -> list[list[tuple[int, int, int]]]:
    """Groups of (face, row, col) border texels that look along the same direction (seam fov)."""
    d = face_directions(n, "fov", normalize=False)
    groups: dict[tuple[int, int, int], list[tuple[int, int, int]]] = {}
    for f in range(6):
        for r in range(n):
            for c in range(n):
                if r in (0, n - 1) or c in (0, n - 1):
                    key = tuple(int(round(v * (n - 1))) for v in d[f, r, c])
                    groups.setdefault(key, []).append((f, r, c))
    return [g for g in groups.values() if len(g) > 1]


def with_shared_edges_averaged(values: np.ndarray) -> np.ndarray:
    out = values.copy()
    for group in shared_texels(values.shape[1]):
        mean = np.mean([values[t] for t in group], axis=0)
        for t in group:
            out[t] = mean
    return out
