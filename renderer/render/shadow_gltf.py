"""The glTF scene's casters in a shadow tile: OPAQUE materials as plain depth (one draw),
MASK materials with their alpha cutout (a texel under alphaCutoff casts nothing), and BLEND
materials as if MASK with a cutoff of 0.5 (a pane of alpha 0.2 lets the light through, an
alpha-blended leaf or fence casts its shape), the common choice of engines that bake.
"""

from __future__ import annotations

import weakref
from typing import Any, cast

import moderngl
import numpy as np

from ..gltf.model import MaterialData
from .gl_cache import Scope
from .gl_samplers import GLSampler
from .gltf_scene import GpuScene
from .gltf_shaders import FLOATS_PER_VERTEX
from .shadow_shaders import CUTOUT_FS, CUTOUT_VS

BLEND_CUTOFF = 0.5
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


class GltfCasters:
    """Draws the scene's casters into the bound tile (`draw(viewproj bytes)`)."""

    def __init__(
        self, ctx: moderngl.Context, depth: moderngl.Program, gpu: GpuScene, scope: Scope
    ) -> None:
        self.ctx, self.gpu = ctx, gpu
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
        # Opaque runs merged where they are back to back; cutout ranges one by one.
        self.solid: list[tuple[int, int]] = []
        self.cutout: list[tuple[int, int, MaterialData, float]] = []
        for r in (*gpu.opaque, *gpu.blend):
            m = gpu.materials[r.material]
            c = cutoff(m)
            if c is not None:
                self.cutout.append((r.first, r.count, m, c))
            elif self.solid and sum(self.solid[-1]) == r.first:
                self.solid[-1] = (self.solid[-1][0], self.solid[-1][1] + r.count)
            else:
                self.solid.append((r.first, r.count))
        self.masked = None
        if self.cutout:
            prog = _cutout_program(ctx)
            self.masked = scope.add(
                ctx.vertex_array(
                    prog,
                    [(gpu.vbo, *_CUTOUT_FORMAT)],
                    index_buffer=gpu.ibo,
                    index_element_size=4,
                )
            )

    def draw(self, vp: bytes) -> None:
        self.depth_vp.write(vp)
        for first, count in self.solid:
            self.depth.render(moderngl.TRIANGLES, vertices=count, first=first)
        if self.masked is None:
            return
        prog = self.masked.program
        cast(moderngl.Uniform, prog["u_viewproj"]).write(vp)
        try:
            for first, count, m, c in self.cutout:
                self._bind(prog, m, c)
                self.masked.render(moderngl.TRIANGLES, vertices=count, first=first)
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
