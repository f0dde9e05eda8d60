"""Which of the request's triangles a light's shadow map needs.

A triangle lying on a face of the scene's bounding box, with the light on the box's side
of that face, shadows nothing: every receiver lies in the box, so the segment from it to
the light stays inside the box and cannot cross the face (for a directional light: its
rays leave the box through the faces its travel direction points away from). A ground
plane at the bottom of the scene under a sun, or the walls of a room around a point light,
are then left out of the map: their fill was most of a shadow map's cost on llvmpipe, and
the directional fit to what remains gives the map finer texels.

A tile draws the request's index buffer as it is, in the runs between the triangles it
leaves out.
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
    """Which of the request's triangles lie on a face of the box, and where the rest lie."""

    closed: int  # leading triangles of closed objects (may be drawn with back faces culled)
    count: int  # triangles
    on_face: list[tuple[int, int]]  # (triangle, face) of those on a face, by triangle
    bounds: dict[int, tuple[np.ndarray, np.ndarray]]  # of INTERIOR and of each face's

    def caster_bounds(self, skip: frozenset[int]) -> tuple[np.ndarray, np.ndarray] | None:
        boxes = [b for g, b in self.bounds.items() if g not in skip]
        if not boxes:
            return None
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def ranges(self, skip: frozenset[int]) -> list[tuple[int, int, bool]]:
        """(first index, index count, closed) of the runs of triangles left to draw."""
        cuts = [t for t, face in self.on_face if face in skip]
        out: list[tuple[int, int, bool]] = []
        start = 0
        for stop in [*cuts, self.count]:
            for lo, hi, closed in ((start, min(stop, self.closed), True),
                                   (max(start, self.closed), stop, False)):  # fmt: skip
                if hi > lo:
                    out.append((3 * lo, 3 * (hi - lo), closed))
            start = stop + 1
        return out


def group(
    positions: np.ndarray, indices: np.ndarray, closed: int, lo: np.ndarray, hi: np.ndarray
) -> CasterGroups:
    """Find the triangles (`closed` leading indices are of closed objects) all three of whose
    corners lie on one face of the box (lo, hi). A few passes over the arrays: this runs for
    every render, beside a shadow map that costs milliseconds."""
    tol = 1e-6 * max(float(np.max(hi - lo)), 1e-6)
    cols = np.ascontiguousarray(positions.T)  # (3, V): reductions along rows are fast
    bits = np.zeros(cols.shape[1], dtype=np.uint8)
    for k in range(6):
        c = cols[k // 2]
        on_k = c <= lo[k // 2] + tol if k % 2 == 0 else c >= hi[k // 2] - tol
        bits |= on_k.view(np.uint8) << k
    tri = indices.reshape(-1, 3)
    bt = bits[indices]
    on = bt[0::3] & bt[1::3] & bt[2::3]
    sel = np.flatnonzero(on)
    box = (np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64))
    if not len(sel):  # the common case: every triangle is interior
        return CasterGroups(closed // 3, len(tri), [], {INTERIOR: box})
    # The interior's bounds: of every vertex but those only triangles on a face use.
    uses = np.bincount(indices, minlength=cols.shape[1])
    uses -= np.bincount(tri[sel].reshape(-1), minlength=cols.shape[1])
    bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    if len(sel) < len(tri):
        used = uses > 0  # (a 2D boolean gather is slow in numpy: one row at a time)
        rows = [c[used] for c in cols]
        bounds[INTERIOR] = (
            np.array([r.min() for r in rows], dtype=np.float64),
            np.array([r.max() for r in rows], dtype=np.float64),
        )
    on_face: list[tuple[int, int]] = []
    faces: dict[int, list[int]] = {}
    for t, b in zip(sel.tolist(), on[sel].tolist(), strict=True):
        face = (b & -b).bit_length() - 1  # the first face it lies on
        on_face.append((t, face))
        faces.setdefault(face, []).append(t)
    for face, ts in faces.items():
        c = cols[:, tri[ts].reshape(-1)]
        bounds[face] = (c.min(axis=1).astype(np.float64), c.max(axis=1).astype(np.float64))
    return CasterGroups(closed // 3, len(tri), on_face, bounds)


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
