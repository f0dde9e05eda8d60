"""Render the six faces (and every mip level) of a probe with OpenGL.

Each level is one pass into a column atlas holding all six faces, read back with a single
call (very large multisampled passes split the faces into smaller atlases). A pass is
(face size n, tan(fov/2), supersampling k, MSAA samples): sub-pixels of an n*k render are
box-filtered k x k on the GPU, so every texel's footprint is centred on its own
stretch-mapped direction. Border texels are then averaged across
faces (seams.py) for seam "fov".
"""

from __future__ import annotations

import time
from typing import Any, cast

import moderngl
import numpy as np

from .. import skylight
from ..request import RenderRequest
from ..skylight import EnvironmentCache
from ..skylight.glsl import DFG_UNIT
from . import lights as light_uniforms
from . import shaders, shadow_cache, shadow_pass
from .chunks import DEFAULT_CHUNK_TRIANGLES
from .environment import SkyImageCache
from .face_passes import FacePasses, finish_level
from .geometry import SceneGeometry, build_geometry
from .gl_cache import GLCache, Scope
from .gl_context import get_context
from .gltf_scene import GpuScene, SceneCache
from .passes import Pass, face_groups, plan_passes, texel_bytes
from .scene_draw import Drawables
from .seams import average_edges
from .shadow_cache import ShadowMaps

MAX_CACHED_TARGET_BYTES = 512 << 20  # render targets kept for reuse between renders
DEFAULT_SCENE_CACHE_BYTES = 1 << 30  # uploaded glTF scenes kept between renders
MAX_GLTF_PROGRAMS = 64  # material variants x light counts kept between renders


class CubeRenderer(FacePasses):
    """Owns compiled programs and a bounded set of reusable render targets; a render's
    scene buffers are released after it. Programs: renderer_programs.py; passes and
    targets: face_passes.py."""

    def __init__(
        self,
        ctx: moderngl.Context | None = None,
        scene_cache_bytes: int = DEFAULT_SCENE_CACHE_BYTES,
        chunk_triangles: int = DEFAULT_CHUNK_TRIANGLES,
    ) -> None:
        self.ctx = ctx or get_context()
        self.max_samples = int(self.ctx.info["GL_MAX_SAMPLES"])
        self.max_dim = min(
            int(self.ctx.info["GL_MAX_TEXTURE_SIZE"]),
            int(self.ctx.info["GL_MAX_RENDERBUFFER_SIZE"]),
        )
        self.programs = GLCache(capacity=16)
        # Every program one render uses stays until it ends (nbytes 1 each: trim() bounds them).
        self.gltf_programs = GLCache(capacity=1 << 30, max_bytes=MAX_GLTF_PROGRAMS, keep=1 << 30)
        self.scenes = SceneCache(self.ctx, scene_cache_bytes, chunk_triangles)
        self.sky_images = SkyImageCache(self.ctx)  # image backgrounds (pipeline loads)
        # A pass uses up to three targets (draw, resolve, filtered); they stay while it runs.
        self.targets = GLCache(capacity=6, max_bytes=MAX_CACHED_TARGET_BYTES, keep=3)
        self.shadow_targets = GLCache(capacity=2, max_bytes=MAX_CACHED_TARGET_BYTES, keep=1)
        self.shadow_maps = ShadowMaps(self.shadow_targets)  # atlases by scene and lights
        self.environments = EnvironmentCache(self.ctx)  # sky light and bounces
        self._bounces = skylight.BounceRenderer(self._bounce_faces, self.ctx, self.environments)
        self.post_prog = self.ctx.program(
            vertex_shader=shaders.POST_VS, fragment_shader=shaders.POST_FS
        )
        self.post_vao = self.ctx.vertex_array(self.post_prog, [])
        # Milliseconds of the last render: GPU work until finished, then the readback.
        self.last_timings: dict[str, float] = {}
        self._mark = 0.0
        self._depth = 0  # renders in progress (a sky-light chain renders inside its probe)
        self._last_geometry: tuple[Any, list[Any], SceneGeometry] | None = None

    def release(self) -> None:
        self.scenes.clear()
        self.sky_images.clear()
        self.gltf_programs.clear()
        self.programs.clear()
        self.targets.clear()
        self.shadow_maps.clear()
        self.shadow_targets.clear()
        self.environments.clear()
        self.post_vao.release()
        self.post_prog.release()

    def _bounce_faces(
        self, req: RenderRequest, gltf: GpuScene | None, sky_mask: bool
    ) -> np.ndarray:
        """The sky chain's render callback: level 0 of a bounce probe."""
        return self.render(req, gltf=gltf, sky_mask=sky_mask)[0]

    # -- public -------------------------------------------------------------------------

    def render(
        self,
        req: RenderRequest,
        geometry: SceneGeometry | None = None,
        gltf: GpuScene | None = None,
        sky_mask: bool = False,
    ) -> list[np.ndarray]:
        """Every level as (6, n, n, 4): uint8 sRGB for rgba8, float16 linear for rgba16f.
        `gltf` is an uploaded scene (`self.scenes`) the request's own objects add to.
        `sky_mask`: every surface black, no lights (bounce 0 of renderer/skylight)."""
        if req.scene.gltf is not None and gltf is None:  # never silently without the file
            raise ValueError("scene.gltf names a scene: pass it (renderer.pipeline loads it)")
        geometry = geometry if geometry is not None else self._geometry(req)
        # First, as renders of their own: the environment chain its surfaces are lit by.
        # Nested renders must not trim: the scene cache would release `gltf` under this one.
        self._depth += 1
        try:
            # No chain where it would change no pixel (skylight/skip.py).
            env = None
            if not sky_mask and skylight.chain_changes_pixels(req, geometry, gltf, self.sky_images):
                env = skylight.environment(self._bounces, req, geometry, gltf)
            eight_bit = req.pixel == "rgba8"
            self.last_timings = {"draw_ms": 0.0, "read_ms": 0.0}
            self._mark = time.perf_counter()
            with Scope() as scope:
                ref = req.scene.gltf
                lights = light_uniforms.scene_lights(
                    req.scene.lights,
                    gltf.imported.lights if gltf is not None and ref and ref.lights else (),
                    shadows=ref.shadows if ref is not None else True,
                    background=req.scene.background,
                )
                if sky_mask:
                    lights = []
                # Unlit surfaces read no shadow; a kept atlas is this scene's (shadow_cache).
                plan, atlas, map_key = None, None, ""
                if any(x.shadows for x in lights) and skylight.reads_light(geometry, gltf):
                    map_key = shadow_cache.map_key(req, geometry, lights)
                    atlas = self.shadow_maps.find(map_key)
                    plan = (
                        atlas.plan
                        if atlas is not None
                        else shadow_pass.plan(req, geometry, gltf, lights, self.max_dim)
                    )
                scene_prog = self._scene_program(req, lights, plan is not None, env, sky_mask)
                scene = Drawables(
                    self._upload(geometry, scene_prog, scope),
                    self._gltf_draw(req, gltf, lights, scope, plan is not None, env, sky_mask)
                    if gltf is not None
                    else None,
                )
                # The energy compensation of every lit program reads the DFG table.
                self.environments.dfg().use(DFG_UNIT)
                for prog in self._lit_programs(scene_prog, scene):
                    if "u_dfg" in prog:
                        cast(moderngl.Uniform, prog["u_dfg"]).value = DFG_UNIT
                if env is not None:
                    self.environments.bind(env)
                    for prog in self._lit_programs(scene_prog, scene):
                        self.environments.write_uniforms(prog, env, req.scene.sky_light)
                if plan is not None:
                    if atlas is None:
                        atlas = shadow_pass.draw_atlas(
                            self.ctx, self.shadow_maps, plan, geometry, gltf, scope
                        )
                        self.shadow_maps.keep(map_key, atlas)
                    atlas.write_uniforms(scene_prog)
                    if scene.gltf is not None:
                        for vao in scene.gltf.vaos.values():
                            atlas.write_uniforms(vao.program)
                    atlas.bind()
                levels = []
                for p in plan_passes(req, self.max_samples):
                    # The 1x1 level of a seam-free map is the mean of all faces: average
                    # linearly.
                    srgb_out = eight_bit and not (p.size == 1 and req.seam == "fov")
                    level = self._render_pass(req, p, scene, srgb_out)
                    if req.seam == "fov":
                        average_edges(level)
                    levels.append(finish_level(level, eight_bit))
                return levels
        finally:
            self._depth -= 1
            if self._depth == 0:
                self.targets.trim()
                self.shadow_maps.trim()
                self.shadow_targets.trim()
                self.gltf_programs.trim()
                self.scenes.trim()
                self.sky_images.trim()

    def _geometry(self, req: RenderRequest) -> SceneGeometry:
        """build_geometry, kept for the next render of the same objects, position and near:
        a probe's bounce probes share its objects list (model_copy) and its position."""
        key = (id(req.scene.objects), tuple(req.position), req.near)
        if self._last_geometry is not None and self._last_geometry[0] == key:
            return self._last_geometry[2]
        geometry = build_geometry(req.scene, req.position, req.near)
        self._last_geometry = (key, req.scene.objects, geometry)  # holds the list: id stays
        return geometry

    def _render_pass(
        self, req: RenderRequest, p: Pass, scene: Drawables, srgb_out: bool
    ) -> np.ndarray:
        m = p.render_size
        direct = p.k == 1 and p.msaa == 1
        # Anything filtered (MSAA resolve, box filter) stays linear float until the last step.
        drawn = texel_bytes(srgb_out and direct, p.msaa, depth=True)  # what _render_faces draws
        parts = [
            self._render_faces(req, p, scene, srgb_out, faces)
            for faces in face_groups(m, drawn, self.max_dim)
        ]
        return parts[0] if len(parts) == 1 else np.concatenate(parts)


_renderer: CubeRenderer | None = None


def get_renderer() -> CubeRenderer:
    global _renderer
    if _renderer is None:
        _renderer = CubeRenderer()
    return _renderer


def render_levels(req: RenderRequest) -> list[np.ndarray]:
    return get_renderer().render(req)
