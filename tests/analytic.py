"""Reference values computed straight from the conventions, independent of the renderer.

Nothing here imports `renderer`: the face table below is written out by hand from the OpenGL /
KTX2 cube-map table that README.md states, so a face mirrored in `renderer.conventions` makes
the tests that use these references fail (tests/test_conventions.py compares the two tables).
"""

from __future__ import annotations

from collections import defaultdict
from functools import cache

import numpy as np

FACE_ORDER = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


def gl_face_direction(face: int, sc: np.ndarray, tc: np.ndarray) -> np.ndarray:
    """Unnormalised direction of face coordinates (sc, tc) on `face`, the README's table."""
    one = np.ones(np.broadcast(sc, tc).shape)
    sc = sc * one
    tc = tc * one
    table = (
        (one, -tc, -sc),  # +X (1, -tc, -sc)
        (-one, -tc, sc),  # -X (-1, -tc, sc)
        (sc, one, tc),  # +Y (sc, 1, tc)
        (sc, -one, -tc),  # -Y (sc, -1, -tc)
        (sc, -tc, one),  # +Z (sc, -tc, 1)
        (-sc, -tc, -one),  # -Z (-sc, -tc, -1)
    )
    return np.stack(table[face], axis=-1)


def texel_centres(n: int, seam: str) -> np.ndarray:
    """sc (or tc) of texel i: 2(i+0.5)/N - 1 with seam none, 2i/(N-1) - 1 with seam fov."""
    i = np.arange(n, dtype=np.float64)
    return 2.0 * i / (n - 1) - 1.0 if seam == "fov" else 2.0 * (i + 0.5) / n - 1.0


def texel_directions(n: int, seam: str, normalize: bool = True) -> np.ndarray:
    """Direction of every texel centre, (6, n, n, 3) indexed [face, row, col]."""
    c = texel_centres(n, seam)
    sc, tc = c[None, :], c[:, None]  # column i gives sc, row j gives tc
    d = np.stack([gl_face_direction(f, sc, tc) for f in range(6)])
    return d / np.linalg.norm(d, axis=-1, keepdims=True) if normalize else d


def srgb8(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encode, written out here so tests do not lean on renderer.encode.srgb."""
    v = np.clip(linear, 0.0, 1.0)
    enc = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.floor(enc * 255.0 + 0.5).astype(np.int64)


def direction_sky(n: int, seam: str) -> np.ndarray:
    """Linear radiance 0.5*d + 0.5 at every texel centre: (6, n, n, 3)."""
    return 0.5 * texel_directions(n, seam) + 0.5


def _face_axes(face: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The table's direction at (0, 0) and its slopes along sc and tc (it is affine)."""
    zero, one = np.zeros(()), np.ones(())
    origin = gl_face_direction(face, zero, zero)
    return (
        origin,
        gl_face_direction(face, one, zero) - origin,
        gl_face_direction(face, zero, one) - origin,
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# Cached for the whole run (read-only): the footprint of a level (2048^2 samples a face) was
# computed afresh by each of the mip tests sharing it, most of test_direction_sky's time.
@cache
def direction_sky_footprint(n: int, seam: str, sub: int | None = None) -> np.ndarray:
    """Mean of 0.5*d + 0.5 over each texel's footprint, uniform in face coordinates."""
    sub = sub or max(2, min(24, 2048 // n))  # small footprints need few samples
    h = 2.0 / (n - 1) if seam == "fov" else 2.0 / n
    offsets = (np.arange(sub) + 0.5) / sub * h - h / 2
    coords = (texel_centres(n, seam)[:, None] + offsets[None, :]).reshape(-1)
    out = np.empty((6, n, n, 3))
    for f in range(6):
        origin, right, down = _face_axes(f)
        # a big grid (up to 2048^2 samples a face): broadcasting, not gl_face_direction's stack
        d = origin + coords[None, :, None] * right + coords[:, None, None] * down
        d /= np.sqrt(np.einsum("...k,...k->...", d, d))[..., None]
        out[f] = 0.5 * d.reshape(n, sub, n, sub, 3).mean(axis=(1, 3)) + 0.5
    return _frozen(out)


def equirect_directions(w: int, h: int) -> np.ndarray:
    c = np.arange(w)
    r = np.arange(h)
    phi = 2 * np.pi * (c + 0.5) / w - np.pi
    theta = np.pi / 2 - np.pi * (r + 0.5) / h
    phi, theta = np.meshgrid(phi, theta)
    return np.stack(
        [np.cos(theta) * np.sin(phi), np.sin(theta), -np.cos(theta) * np.cos(phi)], axis=-1
    )


@cache
def shared_texels(n: int) -> list[list[tuple[int, int, int]]]:
    """Groups of (face, row, col) border texels that look along the same direction (seam fov).

    Matched by their unit directions (to 1e-9), not by index arithmetic; the count is then
    checked against the cube's shape: 12 edges of n-2 texel pairs and 8 corners of three.
    """
    d = texel_directions(n, "fov")
    border = np.zeros((n, n), dtype=bool)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    groups: dict[tuple[int, ...], list[tuple[int, int, int]]] = defaultdict(list)
    for f in range(6):
        for r, c in zip(*np.nonzero(border), strict=True):
            key = tuple(int(v) for v in np.rint(d[f, r, c] * 1e9))
            groups[key].append((f, int(r), int(c)))
    shared = [g for g in groups.values() if len(g) > 1]
    sizes = sorted(len(g) for g in shared)
    assert sizes == [2] * (12 * (n - 2)) + [3] * 8, "edge texels did not pair up"
    for g in shared:
        assert len({f for f, _, _ in g}) == len(g), "twins must lie on different faces"
    return shared


def with_shared_edges_averaged(values: np.ndarray) -> np.ndarray:
    out = values.copy()
    for group in shared_texels(values.shape[1]):
        mean = np.mean([values[t] for t in group], axis=0)
        for t in group:
            out[t] = mean
    return out
