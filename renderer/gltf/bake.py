"""One primitive into world space: flat normals and derived tangents (once per geometry),
then per instance positions, the normal matrix and the winding of mirrored instances."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .model import DrawItem, GltfError
from .primitives import Geometry


def _unit(v: np.ndarray, fallback: tuple[float, float, float]) -> np.ndarray:
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    ok = length > 1e-20
    if ok.all():
        return v / length[:, None]
    out = v / np.where(ok, length, 1.0)[:, None]
    out[~ok] = fallback
    return out


def column_bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) per column of (V, k) points. A reduction along axis 0 of a C-ordered
    (V, 3) array runs about 15x slower in numpy than one per strided column."""
    cols = points.T
    lo = np.array([cols[k].min() for k in range(len(cols))], dtype=points.dtype)
    hi = np.array([cols[k].max() for k in range(len(cols))], dtype=points.dtype)
    return lo, hi


def prepare(g: Geometry, tangent_uv: int | None) -> Geometry:
    """Local-space completion, done once per geometry however many nodes use it: flat
    normals where NORMAL is missing (every triangle gets its own three vertices), and tangents
    derived where a normal map needs them (`tangent_uv`: its UV set). Both move to world
    space like the file's own normals and tangents (inverse transpose; w times sign(det)), so
    doing this before baking gives the same directions as doing it per instance."""
    if g.normals is None:
        flat = g.tris.ravel()
        tri_pos = g.positions[flat].reshape(-1, 3, 3).astype(np.float64)
        face = np.cross(tri_pos[:, 1] - tri_pos[:, 0], tri_pos[:, 2] - tri_pos[:, 0])
        g = Geometry(
            positions=g.positions[flat],
            tris=np.arange(len(flat), dtype=np.uint32).reshape(-1, 3),
            normals=np.repeat(_unit(face, (0.0, 0.0, 1.0)), 3, axis=0).astype(np.float32),
            tangents=None if g.tangents is None else g.tangents[flat],
            uv0=None if g.uv0 is None else g.uv0[flat],
            uv1=None if g.uv1 is None else g.uv1[flat],
            colors=None if g.colors is None else g.colors[flat],
        )
    if g.tangents is None and tangent_uv is not None:
        uv = g.uv0 if tangent_uv == 0 else g.uv1
        if uv is not None:
            assert g.normals is not None
            g = replace(g, tangents=derive_tangents(g.positions, g.normals, uv, g.tris))
    return g


def bake(g: Geometry, world: np.ndarray, material: int, node: int) -> DrawItem | None:
    """One instance of a prepared geometry in world space; None for an instance scaled to
    nothing (it covers no area)."""
    assert g.normals is not None, "prepare() first"
    m3 = world[:3, :3]
    with np.errstate(over="ignore", invalid="ignore"):
        det = float(np.linalg.det(m3))
    if not np.isfinite(det):  # finite entries whose product overflows
        raise GltfError(f"nodes[{node}]", "world matrix overflows (node transforms)")
    if abs(det) < 1e-30:
        return None
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is checked just below
        pos = (g.positions.astype(np.float64) @ m3.T + world[:3, 3]).astype(np.float32)
    if not (np.isfinite(pos.min()) and np.isfinite(pos.max())):
        raise GltfError(f"nodes[{node}]", "world-space positions overflow (node transforms)")
    tris = g.tris[:, [0, 2, 1]] if det < 0 else g.tris  # mirrored: the front face flips
    normal_matrix = np.linalg.inv(m3).T
    normal_matrix = (normal_matrix / np.abs(normal_matrix).max()).astype(np.float32)  # no overflow
    normals = _unit(g.normals @ normal_matrix.T, (0.0, 0.0, 1.0))
    tangents = None
    if g.tangents is not None:
        xyz = g.tangents[:, :3] @ m3.T.astype(np.float32)
        xyz -= normals * np.sum(normals * xyz, axis=1, keepdims=True)  # skew from scaling
        xyz = _unit(xyz, (1.0, 0.0, 0.0))
        w = np.where(g.tangents[:, 3] < 0, -1.0, 1.0) * (1.0 if det > 0 else -1.0)
        tangents = np.concatenate([xyz, w[:, None]], axis=1).astype(np.float32)
    return DrawItem(
        positions=np.ascontiguousarray(pos),
        normals=np.ascontiguousarray(normals, dtype=np.float32),
        indices=np.ascontiguousarray(tris, dtype=np.uint32).ravel(),
        material=material,
        tangents=tangents,
        uv0=None if g.uv0 is None else np.ascontiguousarray(g.uv0, np.float32),
        uv1=None if g.uv1 is None else np.ascontiguousarray(g.uv1, np.float32),
        colors=None if g.colors is None else np.ascontiguousarray(g.colors, np.float32),
        node=node,
    )


def derive_tangents(
    pos: np.ndarray, normals: np.ndarray, uv: np.ndarray, tris: np.ndarray
) -> np.ndarray:
    """Per-vertex tangents from per-triangle UV derivatives (Lengyel's method): dP/du and
    dP/dv summed over the triangles at each vertex (area-weighted by construction),
    Gram-Schmidt against the normal. Handedness w makes bitangent = cross(N, T) * w point
    along -dP/dv, the image's up (glTF's UV origin is the top-left corner)."""
    p = pos.astype(np.float64)
    t = uv.astype(np.float64)
    i0, i1, i2 = tris[:, 0], tris[:, 1], tris[:, 2]
    e1, e2 = p[i1] - p[i0], p[i2] - p[i0]
    d1, d2 = t[i1] - t[i0], t[i2] - t[i0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-20
    r = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
    sdir = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r  # dP/du
    tdir = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r  # dP/dv
    corners = tris.ravel()
    tan = _accumulate(corners, np.repeat(sdir, 3, axis=0), len(p))
    bit = _accumulate(corners, np.repeat(tdir, 3, axis=0), len(p))
    n = normals.astype(np.float64)
    tan -= n * np.sum(n * tan, axis=1, keepdims=True)
    # Where UVs are degenerate, any unit vector perpendicular to the normal.
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    fallback = np.cross(n, helper)
    weak = np.linalg.norm(tan, axis=1) < 1e-12
    tan[weak] = fallback[weak]
    tan = _unit(tan, (1.0, 0.0, 0.0))
    w = np.where(np.sum(np.cross(n, tan) * -bit, axis=1) < 0, -1.0, 1.0)
    return np.concatenate([tan, w[:, None]], axis=1).astype(np.float32)


def _accumulate(index: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Sums rows of `values` into n rows by `index` (bincount: much faster than np.add.at)."""
    return np.stack([np.bincount(index, values[:, k], minlength=n) for k in range(3)], axis=1)
