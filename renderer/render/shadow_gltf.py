"""The glTF scene's casters in a shadow tile: OPAQUE materials as plain depth, MASK
materials with their alpha cutout (a texel under alphaCutoff casts nothing), and BLEND
materials as if MASK with a cutoff of 0.5 (a pane of alpha 0.2 lets the light through, an
alpha-blended leaf or fence casts its shape), the common choice of engines that bake.

Items lying flat on a face of the scene's box are left out of the tiles whose light they
cannot shadow anything for (shadow_casters; the request's triangles are left out alike, so
a scene written as request objects and as glTF still renders the same bytes).
"""

from __future__ import annotations

import weakref
from typing import Any, cast

import moderngl
import numpy as np

from ..gltf.model import MaterialData
from .chunks import MultiDraw
from .gl_cache import Scope
from .gl_samplers import GLSampler
from .gltf_scene import GpuScene
from .gltf_shaders import FLOATS_PER_VERTEX
from .shadow_casters import INTERIOR
from .shadow_shaders import CUTOUT_FS, CUTOUT_VS, DILATE
from .shadows import Tile

BLEND_CUTOFF = 0.5
# A dilated corner moves at most 2 x DILATE texels out (DILATE_GS clamps it); one more.
CULL_MARGIN_TEXELS = 2.0 * DILATE + 1.0
BASE_UNIT = 0
# Position (3f), then normal and tangent skipped, uv0, uv1, colour's alpha.
_CUTOUT_FORMAT = ("3f 28x 2f 2f 12x 1f", "in_pos", "in_uv0", "in_uv1", "in_alpha")
_programs: weakref.WeakKeyDictionary[moderngl.Context, moderngl.Program] = (
    weakref.WeakKeyDictionary()
)


def cutoff(m: MaterialData) -> float | None:
    """The alpha under which a material casts nothing (None: it casts where it is)."""
    if m.alpha_mode == "MASK":
        return m.alpha_cutoff
    return BLEND_CUTOFF if m.alpha_mode == "BLEND" else None


def casts(gpu: GpuScene) -> bool:
    return bool(gpu.opaque or gpu.blend)


class GltfGroups:
    """Each item's face of the scene box (lo, hi) it lies flat on (INTERIOR: none), and
    per set of faces left out, the bounds of the rest and the runs that draw it."""

    def __init__(self, gpu: GpuScene, lo: np.ndarray, hi: np.ndarray) -> None:
        tol = 1e-6 * max(float(np.max(hi - lo)), 1e-6)
        self.ranges = [*gpu.opaque, *gpu.blend]
        self.faces: list[np.ndarray] = []
        for r in self.ranges:
            c = np.asarray(r.corners, dtype=np.float64).reshape(-1, 8, 3)
            face = np.full(len(c), INTERIOR)
            for k in reversed(range(6)):
                a, bound = k // 2, (lo, hi)[k % 2][k // 2]
                flat = np.all(np.abs(c[:, :, a] - bound) <= tol, axis=1)
                face[flat] = k
            if len(r.parts) <= 1:  # one item (or a range without its parts)
                face = face[:1] if len(face) else np.array([INTERIOR])
            self.faces.append(face)
        self._cache: dict[frozenset[int], tuple[Any, list[list[tuple[int, int]]]]] = {}
        # Per range: the item each chunk belongs to (a chunk casts where its item does).
        self.chunk_items: list[np.ndarray | None] = []
        for r in self.ranges:
            if r.chunks is None:
                self.chunk_items.append(None)
                continue
            firsts = np.array([f for f, _ in r.parts] if len(r.parts) > 1 else [r.first])
            self.chunk_items.append(np.searchsorted(firsts, r.chunks.firsts, side="right") - 1)

    def _keep(self, skip: frozenset[int]) -> tuple[Any, list[list[tuple[int, int]]]]:
        if skip not in self._cache:
            boxes, runs = [], []
            for r, face in zip(self.ranges, self.faces, strict=True):
                parts = r.parts if len(r.parts) > 1 else ((r.first, r.count),)
                corners = np.asarray(r.corners, dtype=np.float64).reshape(-1, 8, 3)
                out: list[tuple[int, int]] = []
                for i, (first, count) in enumerate(parts):
                    if int(face[i]) in skip:
                        continue
                    boxes.append(corners[i] if len(corners) > i else _box(r.lo, r.hi))
                    if out and sum(out[-1]) == first:
                        out[-1] = (out[-1][0], out[-1][1] + count)
                    else:
                        out.append((first, count))
                runs.append(out)
            box = None
            if boxes:
                pts = np.concatenate(boxes)
                box = (pts.min(axis=0), pts.max(axis=0))
            self._cache[skip] = (box, runs)
        return self._cache[skip]

    def bounds(self, skip: frozenset[int]) -> tuple[np.ndarray, np.ndarray] | None:
        return cast(Any, self._keep(skip)[0])

    def runs(self, skip: frozenset[int]) -> list[list[tuple[int, int]]]:
        """Per range (opaque, then blend), its (first, count) runs to draw."""
        return self._keep(skip)[1]

    def tile_runs(self, tile: Tile) -> list[list[tuple[int, int]]]:
        """`runs(tile.skip)` less the chunks wholly outside the tile, dilation included."""
        skip = np.array(sorted(tile.skip), dtype=np.int64)
        margin = CULL_MARGIN_TEXELS * 2.0 / tile.size
        out = []
        for r, face, items, kept in zip(
            self.ranges, self.faces, self.chunk_items, self.runs(tile.skip), strict=True
        ):
            if r.chunks is None or items is None:
                out.append(kept)
                continue
            mask = ~np.isin(face[items], skip) & r.chunks.clip_visible(tile.viewproj, margin)
            out.append(r.chunks.runs_of(mask))
        return out


def _box(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array([[(lo, hi)[k >> b & 1][b] for b in range(3)] for k in range(8)], float)


class GltfCasters:
    """Draws the scene's casters into the bound tile (`draw(viewproj bytes, tile)`): the
    chunks of the items the tile's light can shadow with that are not wholly outside it."""

    def __init__(
        self,
        ctx: moderngl.Context,
        depth: moderngl.Program,
        gpu: GpuScene,
        groups: GltfGroups,
        scope: Scope,
    ) -> None:
        self.ctx, self.gpu, self.groups = ctx, gpu, groups
        self.multi = MultiDraw(ctx, scope)
        self.depth_vp = cast(moderngl.Uniform, depth["u_viewproj"])
        stride = 4 * FLOATS_PER_VERTEX
        self.depth = scope.add(
            ctx.vertex_array(
                depth,
                [(gpu.vbo, f"3f {stride - 12}x", "in_pos")],
                index_buffer=gpu.ibo,
                index_element_size=4,
            )
        )
        # Per range: None (plain depth) or (material, cutoff).
        self.cutouts: list[tuple[MaterialData, float] | None] = []
        for r in groups.ranges:
            m = gpu.materials[r.material]
            c = cutoff(m)
            self.cutouts.append(None if c is None else (m, c))
        self.masked = None
        if any(c is not None for c in self.cutouts):
            self.masked = scope.add(
                ctx.vertex_array(
                    _cutout_program(ctx),
                    [(gpu.vbo, *_CUTOUT_FORMAT)],
                    index_buffer=gpu.ibo,
                    index_element_size=4,
                )
            )

    def draw(self, vp: bytes, tile: Tile) -> None:
        runs = self.groups.tile_runs(tile)
        self.depth_vp.write(vp)
        solid: list[tuple[int, int]] = []  # back to back opaque runs in one draw
        for out, c in zip(runs, self.cutouts, strict=True):
            if c is None:
                for first, count in out:
                    if solid and sum(solid[-1]) == first:
                        solid[-1] = (solid[-1][0], solid[-1][1] + count)
                    else:
                        solid.append((first, count))
        self.multi.draw(self.depth, solid)
        if self.masked is None:
            return
        prog = self.masked.program
        cast(moderngl.Uniform, prog["u_viewproj"]).write(vp)
        try:
            for out, c in zip(runs, self.cutouts, strict=True):
                if c is None or not out:
                    continue
                self._bind(prog, *c)
                self.multi.draw(self.masked, out)
        finally:  # the context outlives this render: leave no sampler behind
            GLSampler.unbind(BASE_UNIT)

    def _bind(self, prog: moderngl.Program, m: MaterialData, c: float) -> None:
        _set(prog, "u_alpha", float(m.base_color[3]))
        _set(prog, "u_alpha_cutoff", float(c))
        ref = m.base_color_texture
        _set(prog, "u_textured", ref is not None)
        if ref is None:
            return
        _set(prog, "u_uv1", ref.texcoord == 1)
        _set(prog, "u_base_tex", BASE_UNIT)
        self.gpu.textures[(ref.image, True)].use(BASE_UNIT)
        self.gpu.samplers[ref.sampler].use(BASE_UNIT)
        xf = np.asarray(ref.transform, dtype=np.float64).reshape(3, 3)
        if "u_base_xf" in prog:
            data = np.ascontiguousarray(xf.T, dtype="f4").tobytes()
            cast(moderngl.Uniform, prog["u_base_xf"]).write(data)


def _set(prog: moderngl.Program, name: str, value: Any) -> None:
    if name in prog:  # the GLSL compiler drops uniforms a program does not use
        cast(moderngl.Uniform, prog[name]).value = value


def _cutout_program(ctx: moderngl.Context) -> moderngl.Program:
    """One per context, kept (a compile costs tens of milliseconds on llvmpipe)."""
    prog = _programs.get(ctx)
    if prog is None:
        prog = ctx.program(vertex_shader=CUTOUT_VS, fragment_shader=CUTOUT_FS)
        _programs[ctx] = prog
    return prog
