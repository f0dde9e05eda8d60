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
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, cast

import moderngl
import numpy as np

from .. import skylight
from ..conventions import FACE_BASIS
from ..encode.srgb import linear_to_srgb8
from ..request import ColorBackground, GradientBackground, ImageBackground, RenderRequest
from ..skylight import Environment, EnvironmentCache
from . import lights as light_uniforms
from . import shaders, shadow_pass
from .environment import SkyImageCache, sky_uniforms
from .geometry import SceneGeometry, build_geometry
from .gl_cache import GLCache, Scope
from .gl_context import get_context
from .gltf_draw import GltfDraw, frustum_planes
from .gltf_scene import GpuScene, SceneCache
from .passes import Pass, column_major, face_groups, plan_passes, texel_bytes, view_proj
from .seams import average_edges

MAX_CACHED_TARGET_BYTES = 512 << 20  # render targets kept for reuse between renders
DEFAULT_SCENE_CACHE_BYTES = 1 << 30  # uploaded glTF scenes kept between renders
MAX_GLTF_PROGRAMS = 64  # material variants x light counts kept between renders
GL_SRGB8_ALPHA8 = 0x8C43
GL_FRAMEBUFFER_SRGB = 0x8DB9
VERTEX_FORMAT = ("3f 3f 3f 3f 2f", "in_pos", "in_normal", "in_color", "in_emissive", "in_rm")


def _uniform(prog: moderngl.Program, name: str) -> moderngl.Uniform:
    return cast(moderngl.Uniform, prog[name])  # Program.__getitem__ is typed as any member


def _set(prog: moderngl.Program, name: str, value: Any) -> None:
    if name in prog:  # the GLSL compiler drops uniforms a program does not use
        _uniform(prog, name).value = value


@contextmanager
def _srgb_writes(ctx: moderngl.Context, on: bool) -> Iterator[None]:
    if on:
        ctx.enable_direct(GL_FRAMEBUFFER_SRGB)
    try:
        yield
    finally:
        if on:
            ctx.disable_direct(GL_FRAMEBUFFER_SRGB)


@dataclass(frozen=True)
class _SceneDraw:
    """The uploaded scene: closed objects seen from outside first, drawn with back faces
    culled (on llvmpipe that halves their triangle setup), then the two-sided rest."""

    vao: moderngl.VertexArray
    one_sided: int  # leading indices
    count: int  # all indices

    def draw(self, ctx: moderngl.Context) -> None:
        if self.one_sided:
            ctx.enable(moderngl.CULL_FACE)
            try:  # the context outlives this render: never leave culling on for the next
                self.vao.render(moderngl.TRIANGLES, vertices=self.one_sided)
            finally:
                ctx.disable(moderngl.CULL_FACE)
        if self.count > self.one_sided:
            rest = self.count - self.one_sided
            self.vao.render(moderngl.TRIANGLES, vertices=rest, first=self.one_sided)


@dataclass(frozen=True)
class _Drawables:
    """What one render draws: the request's own objects and the glTF scene."""

    objects: _SceneDraw | None
    gltf: GltfDraw | None = None


class CubeRenderer:
    """Owns compiled programs and a bounded set of reusable render targets; a render's
    scene buffers are released after it."""

    def __init__(
        self,
        ctx: moderngl.Context | None = None,
        scene_cache_bytes: int = DEFAULT_SCENE_CACHE_BYTES,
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
        self.scenes = SceneCache(self.ctx, scene_cache_bytes)
        self.sky_images = SkyImageCache(self.ctx)  # image backgrounds (pipeline loads)
        # A pass uses up to three targets (draw, resolve, filtered); they stay while it runs.
        self.targets = GLCache(capacity=6, max_bytes=MAX_CACHED_TARGET_BYTES, keep=3)
        self.shadow_targets = GLCache(capacity=2, max_bytes=MAX_CACHED_TARGET_BYTES, keep=1)
        self.environments = EnvironmentCache(self.ctx)  # sky light and bounces
        self.post_prog = self.ctx.program(
            vertex_shader=shaders.POST_VS, fragment_shader=shaders.POST_FS
        )
        self.post_vao = self.ctx.vertex_array(self.post_prog, [])
        # Milliseconds of the last render: GPU work until finished, then the readback.
        self.last_timings: dict[str, float] = {}
        self._mark = 0.0
        self._depth = 0  # renders in progress (a sky-light chain renders inside its probe)

    def release(self) -> None:
        self.scenes.clear()
        self.sky_images.clear()
        self.gltf_programs.clear()
        self.programs.clear()
        self.targets.clear()
        self.shadow_targets.clear()
        self.environments.clear()
        self.post_vao.release()
        self.post_prog.release()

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
        geometry = (
            geometry if geometry is not None else build_geometry(req.scene, req.position, req.near)
        )
        # First, as renders of their own: the environment chain its surfaces are lit by.
        # Nested renders must not trim: the scene cache would release `gltf` under this one.
        self._depth += 1
        try:
            env = None if sky_mask else skylight.environment(self, req, geometry, gltf)
            eight_bit = req.pixel == "rgba8"
            self.last_timings = {"draw_ms": 0.0, "read_ms": 0.0}
            self._mark = time.perf_counter()
            with Scope() as scope:
                ref = req.scene.gltf
                lights = light_uniforms.scene_lights(
                    req.scene.lights,
                    gltf.imported.lights if gltf is not None and ref and ref.lights else (),
                    shadows=ref.shadows if ref is not None else True,
                )
                if sky_mask:
                    lights = []
                plan = shadow_pass.plan(req, geometry, gltf, lights, self.max_dim)
                scene_prog = self._scene_program(req, lights, plan is not None, env, sky_mask)
                scene = _Drawables(
                    self._upload(geometry, scene_prog, scope),
                    self._gltf_draw(req, gltf, lights, scope, plan is not None, env, sky_mask)
                    if gltf is not None
                    else None,
                )
                if env is not None:
                    self.environments.bind(env)
                    for prog in self._lit_programs(scene_prog, scene):
                        self.environments.write_uniforms(prog, env, req.scene.sky_light)
                if plan is not None:
                    depth_prog = self._program(shaders.DEPTH_FS, shaders.FLAT_VS)
                    atlas = shadow_pass.draw_atlas(
                        self.ctx, depth_prog, self.shadow_targets, plan, geometry, gltf, scope
                    )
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
                    levels.append(_finish(level, eight_bit))
                return levels
        finally:
            self._depth -= 1
            if self._depth == 0:
                self.targets.trim()
                self.shadow_targets.trim()
                self.gltf_programs.trim()
                self.scenes.trim()
                self.sky_images.trim()

    @staticmethod
    def _lit_programs(scene_prog: moderngl.Program, scene: _Drawables) -> list[moderngl.Program]:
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
            return self._program(shaders.BLACK_FS, shaders.SCENE_VS)
        fs = shaders.scene_fs(*light_uniforms.counts(lights), shadows=shadows, env=env is not None)
        prog = self._program(fs, shaders.SCENE_VS)
        _set(prog, "u_eye", tuple(req.position))
        _set(prog, "u_ambient", tuple(req.scene.ambient))
        _set(prog, "u_exposure", req.exposure)
        light_uniforms.write_uniforms(prog, lights)
        return prog

    def _sky_program(self, req: RenderRequest, p: Pass) -> tuple[Any, ...] | None:
        bg = req.scene.background
        if isinstance(bg, ColorBackground):
            return None  # the clear colour
        env = self.sky_images.require(bg.image) if isinstance(bg, ImageBackground) else None
        kind = "gradient" if isinstance(bg, GradientBackground) else "direction"
        kind = env.kind if env is not None else kind
        entry = self._program_entry(
            shaders.sky_fs(kind, snapped=p.antialias), shaders.FULLSCREEN_VS
        )
        prog = entry[0]
        _set(prog, "u_exposure", req.exposure)
        if isinstance(bg, ImageBackground) and env is not None:
            uniforms = sky_uniforms(bg, env)
            env.texture.use(uniforms["u_env"])
            for name, value in uniforms.items():
                _set(prog, name, value)
        if isinstance(bg, GradientBackground):
            _set(prog, "u_zenith", tuple(bg.zenith))
            _set(prog, "u_horizon", tuple(bg.horizon))
            _set(prog, "u_ground", tuple(bg.ground))
        _set(prog, "u_size", float(p.render_size))
        _set(prog, "u_snap", float(p.k))
        _set(prog, "u_tan", p.tan)
        return entry

    # -- passes -------------------------------------------------------------------------

    def _upload(
        self, geometry: SceneGeometry, prog: moderngl.Program, scope: Scope
    ) -> _SceneDraw | None:
        if geometry.triangle_count == 0:
            return None
        vbo = scope.add(self.ctx.buffer(geometry.vertices.astype("f4").tobytes()))
        ibo = scope.add(self.ctx.buffer(geometry.indices.astype("u4").tobytes()))
        vao = scope.add(
            self.ctx.vertex_array(
                prog,
                [(vbo, *VERTEX_FORMAT)],
                index_buffer=ibo,
                index_element_size=4,
                skip_errors=True,
            )
        )
        return _SceneDraw(vao, geometry.one_sided, len(geometry.indices))

    def _target(
        self, shape: tuple[int, int], srgb: bool, samples: int, depth: bool
    ) -> moderngl.Framebuffer:
        """A framebuffer: SRGB8_ALPHA8 (the driver encodes) or linear RGBA32F colour."""

        def make() -> tuple[Any, ...]:
            fmt: dict[str, Any] = (
                {"internal_format": GL_SRGB8_ALPHA8, "dtype": "f1"} if srgb else {"dtype": "f4"}
            )
            parts: list[Any] = []
            try:  # a target the driver refuses must not leave its first parts allocated
                if samples > 1:
                    parts.append(self.ctx.renderbuffer(shape, 4, samples=samples, **fmt))
                else:
                    parts.append(self.ctx.texture(shape, 4, **fmt))
                if depth:
                    parts.append(
                        self.ctx.depth_renderbuffer(shape, samples=samples if samples > 1 else 0)
                    )
                fbo = self.ctx.framebuffer(
                    color_attachments=[parts[0]], depth_attachment=parts[1] if depth else None
                )
            except Exception:
                for obj in reversed(parts):
                    obj.release()
                raise
            return (*parts, fbo)

        nbytes = shape[0] * shape[1] * texel_bytes(srgb, samples, depth)
        return self.targets.get((shape, srgb, samples, depth), make, nbytes)[-1]

    def _render_pass(
        self, req: RenderRequest, p: Pass, scene: _Drawables, srgb_out: bool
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

    def _render_faces(
        self,
        req: RenderRequest,
        p: Pass,
        scene: _Drawables,
        srgb_out: bool,
        faces: tuple[int, ...],
    ) -> np.ndarray:
        """`faces` drawn into one column atlas, filtered and read back: (len(faces), n, n, 4)."""
        ctx = self.ctx
        m, g = p.render_size, len(faces)
        direct = p.k == 1 and p.msaa == 1
        fbo = self._target((m, g * m), srgb_out and direct, p.msaa, depth=True)
        with _srgb_writes(ctx, srgb_out and direct):
            self._draw_faces(req, p, scene, fbo, faces)
            if direct:
                return self._read(fbo, p.size, g, srgb_out)
        src = fbo
        if p.msaa > 1:  # resolve: averages the samples in linear light
            src = self._target((m, g * m), False, 1, depth=False)
            ctx.copy_framebuffer(src, fbo)
        if p.k == 1 and not srgb_out:
            # Resolved linear texels are the output. (The filter pass would otherwise get the
            # resolve target itself as its output: same key, a GL feedback loop.)
            return self._read(src, p.size, g, srgb_out)
        out = self._target((p.size, g * p.size), srgb_out, 1, depth=False)
        with _srgb_writes(ctx, srgb_out):
            out.use()
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.scissor = None
            ctx.viewport = (0, 0, p.size, g * p.size)
            cast(moderngl.Texture, src.color_attachments[0]).use(0)
            _set(self.post_prog, "u_src", 0)
            _set(self.post_prog, "u_k", p.k)
            self.post_vao.render(moderngl.TRIANGLES, vertices=3)
            return self._read(out, p.size, g, srgb_out)

    def _draw_faces(
        self,
        req: RenderRequest,
        p: Pass,
        scene: _Drawables,
        fbo: moderngl.Framebuffer,
        faces: tuple[int, ...],
    ) -> None:
        ctx = self.ctx
        m = p.render_size
        fbo.use()
        ctx.scissor = None
        ctx.disable(moderngl.CULL_FACE)  # only _SceneDraw turns it on, for its first range
        bg = req.scene.background
        # A constant sky is just the clear colour (linear; sRGB targets encode it).
        r, g, b = (
            (req.exposure * c for c in bg.color) if isinstance(bg, ColorBackground) else (0, 0, 0)
        )
        ctx.clear(r, g, b, 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        sky_entry = self._sky_program(req, p)
        sky, sky_vao = sky_entry if sky_entry is not None else (None, None)
        objects, gltf = scene.objects, scene.gltf
        eye = np.asarray(req.position, dtype=np.float64)
        for slot, face in enumerate(faces):
            x, y = 0, slot * m
            ctx.viewport = (x, y, m, m)
            ctx.scissor = (x, y, m, m)
            fwd, right, down = FACE_BASIS[face]
            vp = column_major(view_proj(face, eye, p.tan, req.near, req.far))
            ctx.depth_func = "<"
            if objects is not None:
                _uniform(objects.vao.program, "u_viewproj").write(vp)
                objects.draw(ctx)
            planes = frustum_planes(fwd, right, down, p.tan)
            if gltf is not None:
                gltf.set_view(vp)
                gltf.draw_opaque(eye, planes)
            if sky is not None and sky_vao is not None:
                _set(sky, "u_origin", (float(x), float(y)))
                for name, axis in (("u_fwd", fwd), ("u_right", right), ("u_down", down)):
                    _set(sky, name, tuple(axis))
                ctx.depth_func = "<="
                sky_vao.render(moderngl.TRIANGLES, vertices=3)
            if gltf is not None and gltf.has_blend:  # over the sky, back to front
                ctx.depth_func = "<"
                gltf.draw_blend(eye, planes, fwd, fbo)
        ctx.scissor = None

    def _read(self, fbo: moderngl.Framebuffer, n: int, count: int, srgb: bool) -> np.ndarray:
        """The column of `count` faces as (count, n, n, 4): glReadPixels rows are face rows."""
        buf = np.empty((count * n, n, 4), dtype=np.uint8 if srgb else np.float32)
        self.ctx.finish()
        t_read = time.perf_counter()
        self.last_timings["draw_ms"] += (t_read - self._mark) * 1e3
        fbo.read_into(
            buf, viewport=(0, 0, n, count * n), components=4, dtype="f1" if srgb else "f4"
        )
        self._mark = time.perf_counter()
        self.last_timings["read_ms"] += (self._mark - t_read) * 1e3
        return buf.reshape(count, n, n, 4)


def _finish(level: np.ndarray, eight_bit: bool) -> np.ndarray:
    if not eight_bit:
        return level.astype(np.float16)
    if level.dtype == np.uint8:
        return level
    out = linear_to_srgb8(level)
    out[..., 3] = 255
    return out


_renderer: CubeRenderer | None = None


def get_renderer() -> CubeRenderer:
    global _renderer
    if _renderer is None:
        _renderer = CubeRenderer()
    return _renderer


def render_levels(req: RenderRequest) -> list[np.ndarray]:
    return get_renderer().render(req)
