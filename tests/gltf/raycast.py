"""A numpy ray caster for textured, emissive or unlit quads: the reference the glTF
renderer is compared with, texel by texel.

Independent of the renderer and the importer on purpose: its face table is written out
here from the README's conventions, node matrices are composed here from TRS, texture
transforms follow the KHR_texture_transform spec's matrix, and wrap modes and nearest /
bilinear sampling follow the OpenGL spec. A texel is reported ambiguous when rays a
twentieth of a texel away from its centre disagree (a triangle edge or a texture texel
boundary passes by it): rasteriser and ray cast may then rightly differ.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

CLAMP, MIRROR, REPEAT = 33071, 33648, 10497

# README: texel (i, j) of face f looks along these, with sc across columns, tc down rows.
FACE_DIRECTIONS = (
    lambda sc, tc: (np.ones_like(sc), -tc, -sc),  # +X
    lambda sc, tc: (-np.ones_like(sc), -tc, sc),  # -X
    lambda sc, tc: (sc, np.ones_like(sc), tc),  # +Y
    lambda sc, tc: (sc, -np.ones_like(sc), -tc),  # -Y
    lambda sc, tc: (sc, -tc, np.ones_like(sc)),  # +Z
    lambda sc, tc: (-sc, -tc, -np.ones_like(sc)),  # -Z
)


def texel_directions(n: int, seam: str, jitter: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(6, n, n, 3) unit directions of the texel centres (moved by `jitter` texels)."""
    i = np.arange(n, dtype=np.float64)
    if seam == "fov":
        ci, cj = 2 * (i + jitter[0]) / (n - 1) - 1, 2 * (i + jitter[1]) / (n - 1) - 1
    else:
        ci, cj = 2 * (i + 0.5 + jitter[0]) / n - 1, 2 * (i + 0.5 + jitter[1]) / n - 1
    sc, tc = np.meshgrid(ci, cj)  # sc varies along columns, tc along rows
    out = np.stack([np.stack(np.broadcast_arrays(*f(sc, tc)), -1) for f in FACE_DIRECTIONS])
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def quat_matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def trs(
    translation: tuple[float, float, float] = (0, 0, 0),
    rotation: tuple[float, float, float, float] = (0, 0, 0, 1),
    scale: tuple[float, float, float] = (1, 1, 1),
) -> np.ndarray:
    """glTF's node matrix T * R * S (4x4, acting on column vectors)."""
    m = np.eye(4)
    m[:3, :3] = quat_matrix(rotation) * np.asarray(scale, dtype=np.float64)[None, :]
    m[:3, 3] = translation
    return m


def texture_transform(
    offset: tuple[float, float] = (0, 0), rotation: float = 0.0, scale: tuple[float, float] = (1, 1)
) -> np.ndarray:
    """KHR_texture_transform on (u, v, 1) as the extension's spec defines it: `translation *
    rotation * scale`, the rotation laid out as the spec writes it, rows (cos, sin) and
    (-sin, cos). Multiplied out here element by element: scale first, then the turn, then
    the offset. (The spec's example, offset (0, 1), rotation pi/2, scale 0.5, must show the
    lower-left quadrant: tests/gltf/test_import_convert.py checks that against this.)"""
    c, s = np.cos(rotation), np.sin(rotation)
    sx, sy = scale
    return np.array(
        [[sx * c, sy * s, offset[0]], [-sx * s, sy * c, offset[1]], [0.0, 0.0, 1.0]],
        dtype=np.float64,
    )


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb8(v: np.ndarray) -> np.ndarray:
    v = np.clip(v, 0.0, 1.0)
    enc = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.floor(enc * 255.0 + 0.5).astype(np.int64)


@dataclass
class Quad:
    """A textured quad: `corners` (4, 3) local, counter-clockwise seen from its front, with
    `uv` (4, 2) per UV set; placed by the 4x4 `matrix`. The texture (H, W, 4 uint8, sRGB
    colour, linear alpha) times `factor` is what the quad shows."""

    corners: np.ndarray
    uvs: list[np.ndarray]
    image: np.ndarray
    matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    texcoord: int = 0
    transform: np.ndarray = field(default_factory=lambda: np.eye(3))
    wrap: tuple[int, int] = (REPEAT, REPEAT)
    nearest: bool = True
    factor: tuple[float, float, float] = (1.0, 1.0, 1.0)
    double_sided: bool = False
    cutoff: float | None = None  # MASK: alpha below it is a hole

    def world(self) -> np.ndarray:
        h = np.c_[self.corners, np.ones(4)] @ self.matrix.T
        return h[:, :3]


def _wrap_index(k: np.ndarray, size: int, mode: int) -> np.ndarray:
    if mode == REPEAT:
        return np.mod(k, size)
    if mode == MIRROR:
        m = np.mod(k, 2 * size)
        return np.where(m < size, m, 2 * size - 1 - m)
    return np.clip(k, 0, size - 1)


def sample(quad: Quad, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(linear rgb, alpha, texel-space coordinates) at (..., 2) texture coordinates."""
    uvw = np.c_[uv.reshape(-1, 2), np.ones(uv.size // 2)] @ quad.transform.T
    h, w = quad.image.shape[:2]
    s, t = uvw[:, 0] * w, uvw[:, 1] * h
    lin = np.concatenate([srgb_to_linear(quad.image[..., :3]), quad.image[..., 3:] / 255.0], -1)
    if quad.nearest:
        i = _wrap_index(np.floor(s).astype(np.int64), w, quad.wrap[0])
        j = _wrap_index(np.floor(t).astype(np.int64), h, quad.wrap[1])
        texel = lin[j, i]
    else:  # bilinear on the decoded texels (GL decodes sRGB before filtering)
        s0, t0 = np.floor(s - 0.5), np.floor(t - 0.5)
        fs, ft = (s - 0.5 - s0)[:, None], (t - 0.5 - t0)[:, None]
        i0 = _wrap_index(s0.astype(np.int64), w, quad.wrap[0])
        i1 = _wrap_index(s0.astype(np.int64) + 1, w, quad.wrap[0])
        j0 = _wrap_index(t0.astype(np.int64), h, quad.wrap[1])
        j1 = _wrap_index(t0.astype(np.int64) + 1, h, quad.wrap[1])
        top = lin[j0, i0] * (1 - fs) + lin[j0, i1] * fs
        bottom = lin[j1, i0] * (1 - fs) + lin[j1, i1] * fs
        texel = top * (1 - ft) + bottom * ft
    shape = uv.shape[:-1]
    rgb = texel[:, :3] * np.asarray(quad.factor)
    return rgb.reshape(*shape, 3), texel[:, 3].reshape(shape), np.c_[s, t].reshape(*shape, 2)


def _hit(quad: Quad, eye: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance or inf, uv) of each ray against the quad's two triangles, culling and MASK
    applied."""
    p = quad.world()
    flip = np.linalg.det(quad.matrix[:3, :3]) < 0  # a mirrored node turns its front around
    dist = np.full(dirs.shape[:-1], np.inf)
    uv_out = np.zeros((*dirs.shape[:-1], 2))
    uvset = quad.uvs[quad.texcoord]
    for a, b, c in ((0, 1, 2), (0, 2, 3)):
        e1, e2 = p[b] - p[a], p[c] - p[a]
        normal = np.cross(e1, e2) * (-1 if flip else 1)
        pv = np.cross(dirs, e2)
        det = pv @ e1
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = eye - p[a]
            u = (pv @ tv) * inv
            qv = np.cross(tv, e1)
            v = (dirs @ qv) * inv
            t = (qv @ e2) * inv
        front = (dirs @ normal) < 0
        ok = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        if not quad.double_sided:
            ok &= front
        uv = (1 - u - v)[..., None] * uvset[a] + u[..., None] * uvset[b] + v[..., None] * uvset[c]
        better = ok & (t < dist)
        dist = np.where(better, t, dist)
        uv_out = np.where(better[..., None], uv, uv_out)
    if quad.cutoff is not None:
        _, alpha, _ = sample(quad, uv_out)
        dist = np.where(alpha < quad.cutoff, np.inf, dist)
    return dist, uv_out


def cast(
    quads: list[Quad], eye: tuple[float, float, float], dirs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(linear rgb on a black sky, index of the quad hit or -1, texel coordinates) per ray."""
    eye_v = np.asarray(eye, dtype=np.float64)
    best = np.full(dirs.shape[:-1], np.inf)
    which = np.full(dirs.shape[:-1], -1)
    rgb = np.zeros((*dirs.shape[:-1], 3))
    st = np.zeros((*dirs.shape[:-1], 2))
    for k, quad in enumerate(quads):
        dist, uv = _hit(quad, eye_v, dirs)
        colour, _, coords = sample(quad, uv)
        closer = dist < best
        best = np.where(closer, dist, best)
        which = np.where(closer, k, which)
        rgb = np.where(closer[..., None], colour, rgb)
        st = np.where(closer[..., None], coords, st)
    return rgb, which, st


def reference(
    quads: list[Quad], eye: tuple[float, float, float], n: int, seam: str
) -> tuple[np.ndarray, np.ndarray]:
    """(expected sRGB8 rgb (6, n, n, 3), ambiguous mask (6, n, n))."""
    rgb, which, st = cast(quads, eye, texel_directions(n, seam))
    ambiguous = np.zeros(which.shape, dtype=bool)
    nearest = np.array([q.nearest for q in quads] + [False])[which]  # which = -1: the sky
    for jitter in ((0.05, 0), (-0.05, 0), (0, 0.05), (0, -0.05)):
        _, w2, st2 = cast(quads, eye, texel_directions(n, seam, jitter))
        ambiguous |= w2 != which
        # A texture texel boundary between the two rays (nearest sampling).
        ambiguous |= np.any(np.floor(st2) != np.floor(st), axis=-1) & nearest
    return linear_to_srgb8(rgb), ambiguous


@functools.cache  # project() asks for it for every point it places
def _face_axes() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(forward, right, down) of each face, read off the table above."""
    zero, one = np.zeros(1), np.ones(1)
    out = []
    for f in FACE_DIRECTIONS:
        fwd = np.array([c[0] for c in np.broadcast_arrays(*f(zero, zero))])
        right = np.array([c[0] for c in np.broadcast_arrays(*f(one, zero))]) - fwd
        down = np.array([c[0] for c in np.broadcast_arrays(*f(zero, one))]) - fwd
        out.append((fwd, right, down))
    return out


def project(
    eye: tuple[float, float, float], point: tuple[float, float, float], n: int, seam: str = "fov"
) -> tuple[int, int, int]:
    """(face, row, col) of the texel whose centre looks closest towards `point`."""
    d = np.asarray(point, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    best = max(range(6), key=lambda f: float(d @ _face_axes()[f][0]))
    fwd, right, down = _face_axes()[best]
    depth = float(d @ fwd)
    sc, tc = float(d @ right) / depth, float(d @ down) / depth
    if seam == "fov":
        col, row = (sc + 1) * (n - 1) / 2, (tc + 1) * (n - 1) / 2
    else:
        col, row = (sc + 1) * n / 2 - 0.5, (tc + 1) * n / 2 - 0.5
    return best, int(round(row)), int(round(col))
