"""One primitive instance into world space: positions, the normal matrix, winding for
mirrored instances, flat normals and derived tangents."""

from __future__ import annotations

import numpy as np

from .model import DrawItem
from .primitives import Geometry


def _unit(v: np.ndarray, fallback: tuple[float, float, float]) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    ok = length[:, 0] > 1e-20
    out = np.empty_like(v)
    out[ok] = v[ok] / length[ok]
    out[~ok] = fallback
    return out


def bake(
    g: Geometry, world: np.ndarray, material: int, node: int, tangent_uv: int | None
) -> DrawItem | None:
    """None for an instance scaled to nothing (it covers no area). `tangent_uv` is the UV set
    of the material's normal map when tangents must be derived (None: no normal map)."""
    m3 = world[:3, :3]
    det = float(np.linalg.det(m3))
    if not np.isfinite(det) or abs(det) < 1e-30:
        return None
    pos = (g.positions.astype(np.float64) @ m3.T + world[:3, 3]).astype(np.float32)
    tris = g.tris[:, [0, 2, 1]] if det < 0 else g.tris  # mirrored: front face flips
    uv0, uv1, colors, tangents = g.uv0, g.uv1, g.colors, g.tangents
    if g.normals is None:
        # Flat normals: every triangle gets its own three vertices and its face normal,
        # computed in world space from the (already corrected) counter-clockwise winding.
        flat = tris.ravel()
        pos = pos[flat]
        uv0 = None if uv0 is None else uv0[flat]
        uv1 = None if uv1 is None else uv1[flat]
        colors = None if colors is None else colors[flat]
        tangents = None if tangents is None else tangents[flat]
        tri_pos = pos.reshape(-1, 3, 3).astype(np.float64)
        face = np.cross(tri_pos[:, 1] - tri_pos[:, 0], tri_pos[:, 2] - tri_pos[:, 0])
        normals = np.repeat(_unit(face, (0.0, 0.0, 1.0)), 3, axis=0).astype(np.float32)
        tris = np.arange(len(flat), dtype=np.uint32).reshape(-1, 3)
    else:
        normal_matrix = np.linalg.inv(m3).T
        normals = _unit(g.normals.astype(np.float64) @ normal_matrix.T, (0.0, 0.0, 1.0))
        normals = normals.astype(np.float32)
    if tangents is not None:
        xyz = _unit(tangents[:, :3].astype(np.float64) @ m3.T, (1.0, 0.0, 0.0))
        w = np.where(tangents[:, 3] < 0, -1.0, 1.0) * (1.0 if det > 0 else -1.0)
        tangents = np.concatenate([xyz, w[:, None]], axis=1).astype(np.float32)
    elif tangent_uv is not None:
        uv = uv0 if tangent_uv == 0 else uv1
        if uv is not None:
            tangents = derive_tangents(pos, normals, uv, tris)
    return DrawItem(
        positions=np.ascontiguousarray(pos),
        normals=np.ascontiguousarray(normals),
        indices=np.ascontiguousarray(tris, dtype=np.uint32).ravel(),
        material=material,
        tangents=tangents,
        uv0=None if uv0 is None else np.ascontiguousarray(uv0, np.float32),
        uv1=None if uv1 is None else np.ascontiguousarray(uv1, np.float32),
        colors=None if colors is None else np.ascontiguousarray(colors, np.float32),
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
    tan = np.zeros_like(p)
    bit = np.zeros_like(p)
    for corner in (i0, i1, i2):
        np.add.at(tan, corner, sdir)
        np.add.at(bit, corner, tdir)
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
