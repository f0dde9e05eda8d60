"""Texel directions and ray-shape intersections for the lighting tests, written out here in
numpy from the documented conventions (README, "Conventions"), independent of the renderer."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

# Per face (+X, -X, +Y, -Y, +Z, -Z): forward, right and down axes of the GL cube-map table.
FACES = np.array(
    [
        [[1, 0, 0], [0, 0, -1], [0, -1, 0]],
        [[-1, 0, 0], [0, 0, 1], [0, -1, 0]],
        [[0, 1, 0], [1, 0, 0], [0, 0, 1]],
        [[0, -1, 0], [1, 0, 0], [0, 0, -1]],
        [[0, 0, 1], [1, 0, 0], [0, -1, 0]],
        [[0, 0, -1], [-1, 0, 0], [0, -1, 0]],
    ],
    dtype=np.float64,
)


def texel_directions(n: int, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Unit directions (6, n, n, 3) of texel centres for seam 'fov' (edge texels sit on the
    cube's edges: coordinate -1 + 2 i / (n - 1)), shifted by `offset` texels (x, y)."""
    h = 2.0 / (n - 1)
    coord = -1.0 + h * np.arange(n)
    sc = coord[None, :] + offset[0] * h
    tc = coord[:, None] + offset[1] * h
    d = FACES[:, None, None, 0] + sc[None, ..., None] * FACES[:, None, None, 1]
    d = d + tc[None, ..., None] * FACES[:, None, None, 2]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def hit_sphere(o: np.ndarray, d: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Distance along unit rays d from o to the sphere's first hit (inf where missed)."""
    oc = o - c
    b = np.einsum("...k,k->...", d, oc)
    disc = b * b - (oc @ oc - r * r)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc > 0) & (t > 0), t, np.inf)


def hit_plane_y(o: np.ndarray, d: np.ndarray, y: float, half: float) -> tuple[np.ndarray, ...]:
    """(distance, hit points) of rays on the square y = `y`, |x|, |z| < half (inf: missed)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (y - o[1]) / d[..., 1]
    p = o + np.where(np.isfinite(t) & (t > 0), t, 0.0)[..., None] * d
    inside = (t > 0) & (np.abs(p[..., 0]) < half) & (np.abs(p[..., 2]) < half)
    return np.where(inside, t, np.inf), p


def segment_hits_sphere(p: np.ndarray, q: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Whether the segment from each p to q (a point, or inf along a direction) crosses the
    sphere: its closest point to c lies within r."""
    seg = q - p
    length2 = np.einsum("...k,...k->...", seg, seg)
    t = np.clip(np.einsum("...k,...k->...", c - p, seg) / length2, 0.0, 1.0)
    closest = p + t[..., None] * seg
    return np.linalg.norm(closest - c, axis=-1) < r


def srgb8(linear: np.ndarray | float) -> np.ndarray:
    v = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    enc = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.floor(enc * 255.0 + 0.5).astype(np.int64)


def stable_classes(
    classify: Callable[[int, tuple[float, float]], np.ndarray], n: int
) -> np.ndarray:
    """The class `classify(n, offset)` gives each texel where every sub-texel offset up to 2
    texels agrees, else -1: texels near a shadow edge are not judged."""
    ref = classify(n, (0.0, 0.0))
    out = ref.copy()
    for dx in np.linspace(-2, 2, 9):
        for dy in np.linspace(-2, 2, 9):
            out[classify(n, (dx, dy)) != ref] = -1
    return out
