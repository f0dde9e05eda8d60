"""Drawing an uploaded glTF scene into one face: opaque and masked materials near to far
(single-sided ones with back faces culled, front = CCW), then, after the sky, blended items
back to front along the face's view axis with depth writes off."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, cast

import moderngl
import numpy as np

from ..gltf.model import MaterialData
from . import lights as light_uniforms
from .chunks import MultiDraw
from .gl_samplers import GLSampler
from .gltf_scene import DrawRange, GpuScene
from .gltf_shaders import (
    GLTF_VS,
    SLOTS,
    SRGB_SLOTS,
    UNITS,
    VERTEX_FORMAT,
    Variant,
    gltf_fs,
    material_textures,
)
from .layer_shaders import SHEEN_UNIT

# Alpha stays 1 in every face texel: blend colour only.
BLEND_FUNC = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ZERO, moderngl.ONE)
ONE, ZERO = moderngl.ONE, moderngl.ZERO
MASK_BLEND_FUNC = (ONE, ZERO, ZERO, ONE)  # the sky mask: blended items solid black
SRC1_COLOR = 0x88F9  # GL_SRC1_COLOR (dual-source blending, core in OpenGL 3.3)


def _set(prog: moderngl.Program, name: str, value: Any) -> None:
    if name in prog:  # the GLSL compiler drops uniforms a program does not use
        cast(moderngl.Uniform, prog[name]).value = value


def _write(prog: moderngl.Program, name: str, data: bytes) -> None:
    if name in prog:
        cast(moderngl.Uniform, prog[name]).write(data)


def frustum_planes(fwd: np.ndarray, right: np.ndarray, down: np.ndarray, tan: float) -> np.ndarray:
    """Inward normals (4, 3) of a face's side planes through the eye: a point p (from the
    eye) is inside when |p.right| and |p.down| are at most tan * p.fwd."""
    return np.array([tan * fwd - right, tan * fwd + right, tan * fwd - down, tan * fwd + down])


class GltfDraw:
    """One render's programs and vertex arrays for a scene; they are released with the
    render (`scope`), the scene's buffers and textures stay in the cache."""

    def __init__(
        self,
        ctx: moderngl.Context,
        gpu: GpuScene,
        program: Callable[[str, str], moderngl.Program],
        scope: Any,
        eye: Sequence[float],
        ambient: Sequence[float],
        exposure: float,
        lights: Sequence[Any],
        shadows: bool = False,
        env: bool = False,
        sky_mask: bool = False,
    ) -> None:
        self.ctx, self.gpu = ctx, gpu
        self.multi = MultiDraw(ctx, scope)
        self.sky_mask = sky_mask  # blended items drawn solid black, the alpha kept
        counts = light_uniforms.counts(lights)
        self.vaos: dict[Variant, moderngl.VertexArray] = {}
        self.dual: set[Variant] = set()  # programs with a transmittance output (f_trans)
        for v in {gpu.variants[r.material] for r in (*gpu.opaque, *gpu.blend)}:
            prog = program(gltf_fs(v, counts, shadows=shadows, env=env), GLTF_VS)
            _set(prog, "u_eye", tuple(eye))
            _set(prog, "u_ambient", tuple(ambient))
            _set(prog, "u_exposure", exposure)
            for slot in SLOTS:
                _set(prog, f"u_{slot}_tex", UNITS[slot])
            _set(prog, "u_sheen_e", SHEEN_UNIT)
            light_uniforms.write_uniforms(prog, lights)
            if "TRANSMISSION" in v.layers and "u_transmission" in prog:  # not the sky mask's
                self.dual.add(v)
            self.vaos[v] = scope.add(
                ctx.vertex_array(
                    prog,
                    [(gpu.vbo, *VERTEX_FORMAT)],
                    index_buffer=gpu.ibo,
                    index_element_size=4,
                    skip_errors=True,
                )
            )

    @property
    def has_blend(self) -> bool:
        return bool(self.gpu.blend)

    def set_view(self, viewproj: bytes) -> None:
        for vao in self.vaos.values():
            _write(vao.program, "u_viewproj", viewproj)

    def draw_opaque(self, eye: np.ndarray, planes: np.ndarray) -> None:
        ranges = sorted(self.gpu.opaque, key=lambda r: r.nearness(eye))
        self._draw(ranges, eye, planes)

    def draw_blend(
        self, eye: np.ndarray, planes: np.ndarray, fwd: np.ndarray, fbo: moderngl.Framebuffer
    ) -> None:
        """Back to front by the depth of each item's centre along the face's view axis."""
        ranges = sorted(self.gpu.blend, key=lambda r: -float(np.dot(r.centre - eye, fwd)))
        ctx = self.ctx
        ctx.enable(moderngl.BLEND)
        fbo.depth_mask = False
        try:
            self._draw(ranges, eye, planes, blend=True)
        finally:
            fbo.depth_mask = True
            ctx.disable(moderngl.BLEND)

    def _draw(
        self, ranges: list[DrawRange], eye: np.ndarray, planes: np.ndarray, blend: bool = False
    ) -> None:
        ctx = self.ctx
        if self.gpu.sheen_table is not None:
            self.gpu.sheen_table.use(SHEEN_UNIT)
        try:
            for r in ranges:
                runs = r.runs(eye, planes)
                if not runs:
                    continue
                m = self.gpu.materials[r.material]
                v = self.gpu.variants[r.material]
                vao = self.vaos[v]
                if v in self.dual:  # dst * f_trans: what is behind, filtered
                    ctx.blend_func = (ONE, SRC1_COLOR, ZERO, ONE)  # type: ignore[assignment]
                elif blend:  # the sky mask's alpha is a distance (shaders.BLACK_FS): kept
                    func = MASK_BLEND_FUNC if self.sky_mask else BLEND_FUNC
                    ctx.blend_func = func  # type: ignore[assignment]
                self._bind_material(vao.program, m)
                if m.double_sided:
                    ctx.disable(moderngl.CULL_FACE)
                else:
                    ctx.enable(moderngl.CULL_FACE)
                self.multi.draw(vao, runs)
        finally:  # the context outlives this render: leave no culling or sampler behind
            ctx.disable(moderngl.CULL_FACE)
            for unit in UNITS.values():
                GLSampler.unbind(unit)

    def _bind_material(self, prog: moderngl.Program, m: MaterialData) -> None:
        _set(prog, "u_base_factor", tuple(m.base_color))
        _set(prog, "u_rm_factor", (m.roughness, m.metallic))
        _set(prog, "u_emissive_factor", tuple(m.emissive))
        _set(prog, "u_normal_scale", m.normal_scale)
        _set(prog, "u_occlusion_strength", m.occlusion_strength)
        _set(prog, "u_alpha_cutoff", m.alpha_cutoff)
        lay = m.layers
        _set(prog, "u_f0", lay.dielectric_f0)
        _set(prog, "u_specular_color", tuple(lay.specular_color))
        _set(prog, "u_specular", lay.specular)
        _set(prog, "u_clearcoat", (lay.clearcoat, lay.clearcoat_roughness))
        _set(prog, "u_clearcoat_normal_scale", lay.clearcoat_normal_scale)
        _set(prog, "u_sheen", (*lay.sheen_color, lay.sheen_roughness))
        _set(prog, "u_transmission", lay.transmission)
        depth = lay.thickness / lay.attenuation_distance  # 0 for an infinite distance
        _set(prog, "u_attenuation", (*lay.attenuation_color, depth))
        for slot, ref in material_textures(m).items():
            unit = UNITS[slot]
            self.gpu.textures[(ref.image, slot in SRGB_SLOTS)].use(unit)
            self.gpu.samplers[ref.sampler].use(unit)
            xf = np.asarray(ref.transform, dtype=np.float64).reshape(3, 3)
            _write(prog, f"u_{slot}_xf", np.ascontiguousarray(xf.T, dtype="f4").tobytes())
