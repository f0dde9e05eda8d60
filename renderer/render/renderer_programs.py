"""The face renderer's GL programs: the scene's (lights, shadows, environment), the glTF
scene's material variants and the sky's, each with its uniforms written for one render."""

from __future__ import annotations

from typing import Any

import moderngl
import numpy as np

from .. import sky
from ..request import (
    ColorBackground,
    GradientBackground,
    ImageBackground,
    RenderRequest,
    SkyBackground,
)
from ..skylight import Environment
from . import lights as light_uniforms
from . import shaders
from .environment import SkyImageCache, sky_uniforms
from .gl_cache import GLCache, Scope
from .gl_state import set_uniform, uniform
from .gltf_draw import GltfDraw
from .gltf_scene import GpuScene
from .passes import Pass
from .scene_draw import Drawables


class RendererPrograms:
    """CubeRenderer's program methods (CubeRenderer.__init__ sets what they use)."""

    ctx: moderngl.Context
    programs: GLCache
    gltf_programs: GLCache
    sky_images: SkyImageCache

    @staticmethod
    def _lit_programs(scene_prog: moderngl.Program, scene: Drawables) -> list[moderngl.Program]:
        progs = [scene_prog]
        if scene.gltf is not None:
            progs += [vao.program for vao in scene.gltf.vaos.values()]
        return progs

    def _gltf_draw(
        self,
        req: RenderRequest,
        gpu: GpuScene,
        lights: list[Any],
        scope: Scope,
        shadows: bool,
        env: Environment | None = None,
        sky_mask: bool = False,
    ) -> GltfDraw:
        def program(fs: str, vs: str) -> moderngl.Program:
            fs = shaders.BLACK_FS if sky_mask else fs
            make = lambda: (self.ctx.program(vertex_shader=vs, fragment_shader=fs),)  # noqa: E731
            return self.gltf_programs.get((vs, fs), make, nbytes=1)[0]

        scene = req.scene
        return GltfDraw(
            self.ctx,
            gpu,
            program,
            scope,
            req.position,
            scene.ambient,
            req.exposure,
            lights,
            shadows=shadows,
            env=env is not None,
            sky_mask=sky_mask,
        )

    # -- programs -----------------------------------------------------------------------

    def _program(self, fs: str, vs: str) -> moderngl.Program:
        return self._program_entry(fs, vs)[0]

    def _program_entry(self, fs: str, vs: str) -> tuple[Any, ...]:
        """(program, attribute-less VAO for full-screen passes), cached together."""

        def make() -> tuple[Any, ...]:
            prog = self.ctx.program(vertex_shader=vs, fragment_shader=fs)
            return prog, self.ctx.vertex_array(prog, [])

        return self.programs.get((vs, fs), make)

    def _scene_program(
        self,
        req: RenderRequest,
        lights: list[Any],
        shadows: bool,
        env: Environment | None = None,
        sky_mask: bool = False,
    ) -> moderngl.Program:
        if sky_mask:
            prog = self._program(shaders.BLACK_FS, shaders.SCENE_VS)
            set_uniform(prog, "u_eye", tuple(req.position))
            return prog
        fs = shaders.scene_fs(*light_uniforms.counts(lights), shadows=shadows, env=env is not None)
        prog = self._program(fs, shaders.SCENE_VS)
        set_uniform(prog, "u_eye", tuple(req.position))
        set_uniform(prog, "u_ambient", tuple(req.scene.ambient))
        set_uniform(prog, "u_exposure", req.exposure)
        light_uniforms.write_uniforms(prog, lights)
        return prog

    def _sky_program(self, req: RenderRequest, p: Pass) -> tuple[Any, ...] | None:
        bg = req.scene.background
        if isinstance(bg, ColorBackground):
            return None  # the clear colour
        env = self.sky_images.require(bg.image) if isinstance(bg, ImageBackground) else None
        kind = "gradient" if isinstance(bg, GradientBackground) else "direction"
        kind = "sky" if isinstance(bg, SkyBackground) else kind
        kind = env.kind if env is not None else kind
        entry = self._program_entry(
            shaders.sky_fs(kind, snapped=p.antialias), shaders.FULLSCREEN_VS
        )
        prog = entry[0]
        set_uniform(prog, "u_exposure", req.exposure)
        if isinstance(bg, ImageBackground) and env is not None:
            uniforms = sky_uniforms(bg, env)
            env.texture.use(uniforms["u_env"])
            for name, value in uniforms.items():
                set_uniform(prog, name, value)
        if isinstance(bg, SkyBackground):
            for name, value in sky.uniforms(bg, req.scene.lights).items():
                if isinstance(value, np.ndarray):
                    if name in prog:
                        uniform(prog, name).write(value.tobytes())
                else:
                    set_uniform(prog, name, value)
        if isinstance(bg, GradientBackground):
            set_uniform(prog, "u_zenith", tuple(bg.zenith))
            set_uniform(prog, "u_horizon", tuple(bg.horizon))
            set_uniform(prog, "u_ground", tuple(bg.ground))
        set_uniform(prog, "u_size", float(p.render_size))
        set_uniform(prog, "u_snap", float(p.k))
        set_uniform(prog, "u_tan", p.tan)
        return entry
