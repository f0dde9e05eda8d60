"""Scene objects to one indexed triangle soup with per-vertex material attributes.

Everything is baked into world space once per render, so each face is one draw call (two
when some closed objects can have their back faces culled).
Vertex layout (14 float32): position(3) normal(3) color(3) emissive(3) roughness metallic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..request import Box, Material, Mesh, Plane, Scene, Sphere

FLOATS_PER_VERTEX = 14


@dataclass(frozen=True)
class SceneGeometry:
    vertices: np.ndarray  # (V, 14) float32
    indices: np.ndarray  # (T*3,) uint32
    one_sided: int = 0  # leading indices whose triangles may be drawn with back faces culled
    # Which scene objects those are: what of the geometry depends on the eye, bar the order.
    one_sided_objects: frozenset[int] = frozenset()

    @property
    def triangle_count(self) -> int:
        return len(self.indices) // 3

    def positions(self) -> np.ndarray:
        return np.ascontiguousarray(self.vertices[:, :3])


@lru_cache(maxsize=16)
def _unit_sphere(slices: int, stacks: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit UV sphere: (stacks+1) x (slices+1) grid, pole-degenerate triangles dropped."""
    lat = np.linspace(0.0, np.pi, stacks + 1)[:, None]
    lon = np.linspace(0.0, 2.0 * np.pi, slices + 1)[None, :]
    pts = np.stack(
        [np.sin(lat) * np.cos(lon), np.cos(lat) * np.ones_like(lon), -np.sin(lat) * np.sin(lon)],
        axis=-1,
    ).reshape(-1, 3)
    row = slices + 1
    j, i = np.meshgrid(np.arange(stacks), np.arange(slices), indexing="ij")
    a = j * row + i
    b = a + row
    tris = []
    top = np.stack([a, b, b + 1], axis=-1)  # valid except in the bottom band
    bottom = np.stack([a, b + 1, a + 1], axis=-1)  # valid except in the top band
    tris.append(top[:-1].reshape(-1, 3))
    tris.append(bottom[1:].reshape(-1, 3))
    return pts.astype(np.float64), np.concatenate(tris).astype(np.uint32)


def _quat_matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


_BOX_FACES = [  # normal, u, v (u x v = normal)
    ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
    ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    ((0, 0, -1), (0, 1, 0), (1, 0, 0)),
]


@lru_cache(maxsize=1)
def _unit_box() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pts, nrm, idx = [], [], []
    for f, axes in enumerate(_BOX_FACES):
        n, u, v = (np.array(a, dtype=np.float64) for a in axes)
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            pts.append(0.5 * (n + su * u + sv * v))
            nrm.append(n)
        base = 4 * f
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return np.array(pts), np.array(nrm), np.array(idx, dtype=np.uint32).reshape(-1, 3)


def plane_axes(normal: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Width axis u = normalize(Y x n) (+X when n is parallel to Y), height axis v = n x u."""
    n = np.asarray(normal, dtype=np.float64)
    u = np.cross([0.0, 1.0, 0.0], n)
    if np.linalg.norm(u) < 1e-6:
        u = np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def _object_mesh(obj: Sphere | Box | Plane | Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World-space (positions, normals, triangles) of one object."""
    if isinstance(obj, Sphere):
        unit, tris = _unit_sphere(*obj.segments)
        return np.asarray(obj.center) + obj.radius * unit, unit, tris
    if isinstance(obj, Box):
        pts, nrm, tris = _unit_box()
        rot = _quat_matrix(obj.rotation)
        return (pts * obj.size) @ rot.T + obj.center, nrm @ rot.T, tris
    if isinstance(obj, Plane):
        u, v = plane_axes(obj.normal)
        w, h = obj.size
        corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
        pts = np.array([np.asarray(obj.center) + 0.5 * (a * w * u + b * h * v) for a, b in corners])
        nrm = np.tile(np.asarray(obj.normal), (4, 1))
        return pts, nrm, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
    pts = np.asarray(obj.positions, dtype=np.float64)
    tris = np.asarray(obj.indices, dtype=np.uint32)
    if obj.normals is not None:
        nrm = np.asarray(obj.normals, dtype=np.float64)
        lens = np.linalg.norm(nrm, axis=1, keepdims=True)
        return pts, np.divide(nrm, lens, out=np.zeros_like(nrm), where=lens > 0), tris
    # Flat shading: one vertex per triangle corner, each with its face normal.
    corners = pts[tris]
    fn = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    lens = np.linalg.norm(fn, axis=1, keepdims=True)
    fn = np.divide(fn, lens, out=np.zeros_like(fn), where=lens > 0)
    flat = np.arange(len(tris) * 3, dtype=np.uint32).reshape(-1, 3)
    return corners.reshape(-1, 3), np.repeat(fn, 3, axis=0), flat


def _material_row(m: Material) -> np.ndarray:
    return np.array([*m.color, *m.emissive, m.roughness, m.metallic], dtype=np.float64)


# The near plane's corners lie at most 3 * near from the eye (tan(fov/2) <= 2 at N = 2).
NEAR_CORNER = 3.0


def _seen_from_outside(obj: Sphere | Box | Plane | Mesh, eye: np.ndarray, near: float) -> bool:
    """A sphere or box the eye is outside of, farther than the near plane reaches: its back
    faces are always hidden behind its front faces, so they can be culled."""
    margin = NEAR_CORNER * near
    if isinstance(obj, Sphere):  # the tessellation lies inside the true sphere
        return float(np.linalg.norm(eye - np.asarray(obj.center))) - obj.radius > margin
    if isinstance(obj, Box):
        local = _quat_matrix(obj.rotation).T @ (eye - np.asarray(obj.center))
        outside = np.maximum(np.abs(local) - 0.5 * np.asarray(obj.size), 0.0)
        return float(np.linalg.norm(outside)) > margin
    return False  # planes and meshes are two-sided


def _nearness(pts: np.ndarray, eye: np.ndarray) -> tuple[bool, float]:
    """Sort key: near to far, objects whose bounding sphere holds the eye (ground, rooms)
    last, so that early depth testing shades fewer fragments that are then drawn over."""
    if len(pts) == 0:
        return False, 0.0
    cols = pts.T  # per strided column: far faster in numpy than along axis 0 (exact)
    lo = np.array([cols[k].min() for k in range(3)])
    hi = np.array([cols[k].max() for k in range(3)])
    centre = 0.5 * (lo + hi)
    radius = float(np.linalg.norm(pts - centre, axis=1).max())
    dist = float(np.linalg.norm(centre - eye))
    return dist < radius, max(dist - radius, 0.0)


def build_geometry(
    scene: Scene, eye: Sequence[float] | None = None, near: float = 0.0
) -> SceneGeometry:
    """The scene as one triangle soup. Given the probe position, closed objects seen from
    outside come first (drawn with back faces culled), each group near to far; the image is
    the same as drawing everything two-sided, but for exact depth ties."""
    meshes = [_object_mesh(obj) for obj in scene.objects]
    order: list[int] = list(range(len(meshes)))
    one_sided: set[int] = set()
    if eye is not None:
        at = np.asarray(eye, dtype=np.float64)
        one_sided = {i for i, obj in enumerate(scene.objects) if _seen_from_outside(obj, at, near)}
        keys = [_nearness(pts, at) for pts, _, _ in meshes]
        order.sort(key=lambda i: (i not in one_sided, keys[i]))
    verts: list[np.ndarray] = []
    idx: list[np.ndarray] = []
    base = 0
    for i in order:
        obj, (pts, nrm, tris) = scene.objects[i], meshes[i]
        block = np.empty((len(pts), FLOATS_PER_VERTEX), dtype=np.float32)
        block[:, 0:3] = pts
        block[:, 3:6] = nrm
        block[:, 6:14] = _material_row(obj.material)
        verts.append(block)
        idx.append(tris.reshape(-1) + np.uint32(base))
        base += len(pts)
    if not verts:
        return SceneGeometry(np.zeros((0, FLOATS_PER_VERTEX), np.float32), np.zeros(0, np.uint32))
    one_sided_indices = sum(meshes[i][2].size for i in one_sided)
    return SceneGeometry(
        np.concatenate(verts),
        np.concatenate(idx).astype(np.uint32),
        one_sided_indices,
        frozenset(one_sided),
    )
