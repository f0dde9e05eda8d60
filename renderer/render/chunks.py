"""Chunks of a large mesh for per-face culling: runs of consecutive triangles of one draw
item, each with the box of the vertices it draws, so that a face (and a shadow tile) draws
only the chunks not wholly outside its frustum.

Chunks keep the file's triangle order (no meshlet reordering, such as meshoptimizer's
spatial sort or its meshlet builder would do): the order decides which of two triangles at
the same depth wins under the `<` depth test, and blending order, so reordering would change
bytes. Dropping only chunks whose every box corner lies outside one side plane keeps the
bytes of the draw unculled: clipping would have discarded all of their fragments.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np

# Triangles per chunk at upload (0: no culling, every face draws every triangle; more than
# an item has: whole items, the culling before chunks). Small enough that a chunk of a grid
# written row by row still spans only part of a row.
DEFAULT_CHUNK_TRIANGLES = 256
# Box corner k takes hi on axis b where bit b of k is set.
_BITS = ((np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1).astype(bool)
# A corner counts as outside a plane only beyond this fraction of its distance from the
# eye: float64 here against the float32 projection of the GPU, so a chunk that only
# touches a side plane is kept.
_MARGIN = 1e-6


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(k, 8, 3) corners of k boxes given as (k, 3) lows and highs."""
    return np.where(_BITS[None], hi[:, None, :], lo[:, None, :]).astype(np.float64)


@dataclass(frozen=True)
class Chunks:
    """Index runs (first, count) of a draw range, back to back, with their box corners."""

    firsts: np.ndarray  # (k,) int64, first index
    counts: np.ndarray  # (k,) int64, indices
    corners: np.ndarray  # (k, 8, 3) float64

    @staticmethod
    def join(parts: list[Chunks]) -> Chunks:
        return Chunks(
            np.concatenate([p.firsts for p in parts]),
            np.concatenate([p.counts for p in parts]),
            np.concatenate([p.corners for p in parts]),
        )

    def visible(self, eye: np.ndarray, planes: np.ndarray) -> np.ndarray:
        """(k,) bool: the chunk is not wholly outside one of `planes` (n, 3: inward normals
        through the eye)."""
        rel = self.corners - eye
        d = rel @ planes.T  # (k, 8, n)
        tol = _MARGIN * np.linalg.norm(rel, axis=2)[..., None] * np.linalg.norm(planes, axis=1)
        return ~np.any(np.all(d < -tol, axis=1), axis=1)

    def clip_visible(self, viewproj: np.ndarray, margin: float) -> np.ndarray:
        """(k,) bool: the chunk is not wholly beyond one side plane of the clip volume of
        `viewproj` (world -> clip, 4 x 4) widened by `margin` (NDC units, for the dilation
        of shadow casters). A linear test in clip space: exact for perspective too."""
        h = self.corners @ viewproj[:3, :3].T + viewproj[:3, 3]  # (k, 8, 3): x, y, z
        w = (self.corners @ viewproj[3, :3] + viewproj[3, 3])[..., None] * (1.0 + margin)
        xy = h[..., :2]
        out = np.all(xy > w, axis=1) | np.all(xy < -w, axis=1)  # (k, 2)
        return ~np.any(out, axis=1)

    def runs(self, eye: np.ndarray, planes: np.ndarray) -> list[tuple[int, int]]:
        """(first, count) of the runs of back-to-back visible chunks."""
        return self.runs_of(self.visible(eye, planes))

    def runs_of(self, mask: np.ndarray) -> list[tuple[int, int]]:
        """(first, count) of the runs of back-to-back chunks where `mask` is set."""
        keep = np.flatnonzero(mask)
        if not len(keep):
            return []
        f, c = self.firsts[keep], self.counts[keep]
        cut = np.flatnonzero(f[1:] != f[:-1] + c[:-1]) + 1
        starts = np.concatenate([[0], cut])
        ends = np.concatenate([cut, [len(keep)]]) - 1
        return [(int(f[s]), int(f[e] + c[e] - f[s])) for s, e in zip(starts, ends, strict=True)]


def split(
    positions: np.ndarray, indices: np.ndarray, first: int, per: int, lo: np.ndarray, hi: np.ndarray
) -> Chunks:
    """One item's triangles (local `indices` into `positions`, drawn from index `first` of
    the buffer) in chunks of `per` triangles; (lo, hi) is the item's own box, the bounds of
    a single chunk. `per` at least the item's triangles: one chunk."""
    n = len(indices)
    if n <= 3 * per:
        return Chunks(
            np.array([first], np.int64), np.array([n], np.int64), box_corners(lo[None], hi[None])
        )
    starts = np.arange(0, n, 3 * per)
    # Per column: a gather and reduction of a C-ordered (V, 3) array along axis 0 run
    # several times slower in numpy (bake.column_bounds).
    cols = [np.ascontiguousarray(positions[:, k])[indices] for k in range(3)]
    clo = np.stack([np.minimum.reduceat(c, starts) for c in cols], axis=1)
    chi = np.stack([np.maximum.reduceat(c, starts) for c in cols], axis=1)
    counts = np.diff(np.append(starts, n))
    return Chunks(starts + first, counts, box_corners(clo, chi))


class MultiDraw:
    """Draws index runs of a vertex array in one glMultiDrawElementsIndirect call (its
    command buffer reused, grown as needed, released with `scope`)."""

    def __init__(self, ctx: moderngl.Context, scope: Any) -> None:
        self.ctx, self.scope = ctx, scope
        self.buffer: moderngl.Buffer | None = None

    def draw(self, vao: moderngl.VertexArray, runs: list[tuple[int, int]]) -> None:
        if len(runs) <= 1:
            for first, count in runs:
                vao.render(moderngl.TRIANGLES, vertices=count, first=first)
            return
        # DrawElementsIndirectCommand: count, instanceCount, firstIndex, baseVertex, baseInstance
        cmds = np.zeros((len(runs), 5), dtype=np.uint32)
        cmds[:, 1] = 1
        cmds[:, [2, 0]] = np.asarray(runs, dtype=np.uint32)
        data = cmds.tobytes()
        buffer = self.buffer
        if buffer is None or buffer.size < len(data):
            buffer = self.buffer = self.scope.add(self.ctx.buffer(reserve=max(len(data), 4096)))
        buffer.write(data)
        vao.render_indirect(buffer, moderngl.TRIANGLES, count=len(runs))
