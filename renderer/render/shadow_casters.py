"""Which of the request's triangles a light's shadow map needs.

A triangle lying on a face of the scene's bounding box, with the light on the box's side
of that face, shadows nothing: every receiver lies in the box, so the segment from it to
the light stays inside the box and cannot cross the face (for a directional light: its
rays leave the box through the faces its travel direction points away from). A ground
plane at the bottom of the scene under a sun, or the walls of a room around a point light,
are then left out of the map: their fill was most of a shadow map's cost on llvmpipe, and
the directional fit to what remains gives the map finer texels.

The triangles are regrouped once per render by the face they lie on (6 = none), each group
closed objects first, so a tile draws its casters as a few index ranges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..request import DirectionalLight

INTERIOR = 6  # group of the triangles on no face of the box
# Face k of the box: axis k // 2, the low side for even k, the high side for odd k.
OUTWARD = np.repeat(np.eye(3), 2, axis=0) * np.array([-1.0, 1.0] * 3)[:, None]


@dataclass(frozen=True)
class CasterGroups:
    """The request's index buffer regrouped, and where each group lies."""

    indices: np.ndarray  # uint32, grouped
    # (group, first index, index count, closed: may be drawn with back faces culled)
    ranges: tuple[tuple[int, int, int, bool], ...]
    bounds: dict[int, tuple[np.ndarray, np.ndarray]]  # world bounds of each group present

    def caster_bounds(self, skip: frozenset[int]) -> tuple[np.ndarray, np.ndarray] | None:
        boxes = [b for g, b in self.bounds.items() if g not in skip]
        if not boxes:
            return None
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def group(
    positions: np.ndarray, indices: np.ndarray, closed: int, lo: np.ndarray, hi: np.ndarray
) -> CasterGroups:
    """Regroup the triangles (`closed` leading indices are of closed objects) by the face of
    the box (lo, hi) that all three of their corners lie on."""
    tol = 1e-6 * max(float(np.max(hi - lo)), 1e-6)
    bits = np.zeros(len(positions), dtype=np.uint8)
    for k in range(6):
        a, bound = k // 2, (lo, hi)[k % 2][k // 2]
        bits |= (np.abs(positions[:, a] - bound) <= tol).astype(np.uint8) << k
    tri = indices.reshape(-1, 3)
    on = np.bitwise_and.reduce(bits[tri], axis=1)
    # Lowest set bit = the first face the triangle lies on; none: INTERIOR.
    face = np.full(len(tri), INTERIOR, dtype=np.int64)
    for k in reversed(range(6)):
        face[(on >> k) & 1 == 1] = k
    is_open = np.arange(len(tri)) >= closed // 3
    key = np.where(face == INTERIOR, -1, face) * 2 + is_open  # interior first
    order = np.argsort(key, kind="stable")
    keys = key[order]
    grouped = tri[order]
    ranges: list[tuple[int, int, int, bool]] = []
    bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    ends = np.r_[starts[1:], len(keys)]
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
        k = int(keys[s])
        g = INTERIOR if k < 0 else k // 2
        ranges.append((g, 3 * s, 3 * (e - s), k % 2 == 0))
        pts = positions[grouped[s:e].reshape(-1)]
        b = (pts.min(axis=0).astype(np.float64), pts.max(axis=0).astype(np.float64))
        if g in bounds:
            b = (np.minimum(bounds[g][0], b[0]), np.maximum(bounds[g][1], b[1]))
        bounds[g] = b
    return CasterGroups(grouped.reshape(-1).astype(np.uint32), tuple(ranges), bounds)


def skipped_faces(light: object, lo: np.ndarray, hi: np.ndarray) -> frozenset[int]:
    """Faces of the box (lo, hi) whose triangles cannot shadow anything for this light."""
    if isinstance(light, DirectionalLight):
        d = np.asarray(light.direction, dtype=np.float64)  # travel direction
        return frozenset(k for k in range(6) if float(OUTWARD[k] @ d) > 0.0)
    p = np.asarray(light.position, dtype=np.float64)  # type: ignore[attr-defined]
    inside = [
        (p[k // 2] >= lo[k // 2]) if k % 2 == 0 else (p[k // 2] <= hi[k // 2]) for k in range(6)
    ]
    return frozenset(k for k in range(6) if inside[k])
