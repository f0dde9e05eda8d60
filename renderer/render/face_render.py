"""Render the six faces (and every mip level) of a probe with OpenGL.

Each level is one pass into an atlas holding all six faces, read back with a single
call. A pass is (face size n, tan(fov/2), supersampling k, MSAA samples): sub-pixels
of an n*k render are box-filtered k x k on the GPU, so every texel's footprint is
centred on its own stretch-mapped direction. Border texels are then averaged across
faces (seams.py) for seam "fov".
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import moderngl
import numpy as np

from ..conventions import FACE_BASIS, half_tangent, level_sizes
from ..request import ColorBackground, DirectionalLight, GradientBackground, RenderRequest, Scene
from ..encode.srgb import linear_to_srgb8
from . import shaders
from .geometry import SceneGeometry, build_geometry
from .gl_context import get_context
from .seams import average_edges

MAX_SUPERSAMPLE = 16
GL_SRGB8_ALPHA8 = 0x8C43
GL_FRAMEBUFFER_SRGB = 0x8DB9


@dataclass(frozen=True)
class Pass:
    size: int  # output face edge
    tan: float  # tan(fov / 2)
    k: int  # supersampling factor per axis
    msaa: int  # hardware samples
    antialias: bool = False  # supersampling stands in for MSAA: shade the sky once per texel

    @property
    def render_size(self) -> int:
        return self.size * self.k


def plan_passes(req: RenderRequest, max_samples: int) -> list[Pass]:
    passes = []
    for level, n in enumerate(level_sizes(req.size, req.mipmaps)):
        tan = half_tangent(n, req.seam) if n >= 2 else 1.0
        if level == 0:
            msaa = min(req.samples, max_samples) if req.samples > 1 else 1
            # Samples the driver lacks are made up by supersampling.
            k = math.ceil(math.sqrt(req.samples / msaa)) if req.samples > msaa else 1
            passes.append(Pass(n, tan, k, msaa, antialias=k > 1))
        else:
            k = min(2**level, MAX_SUPERSAMPLE, max(1, req.size // n))
            passes.append(Pass(n, tan, k, 1))
    return passes


def _view_proj(face: int, eye: np.ndarray, tan: float, near: float, far: float) -> np.ndarray:
    fwd, right, down = FACE_BASIS[face]
    # GL's window y grows upwards while faces are stored top row first: the camera's
    # "up" is the face's "down", so a plain glReadPixels yields rows in face order.
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = right, down, -fwd
    view[:3, 3] = -view[:3, :3] @ eye
    proj = np.zeros((4, 4))
    proj[0, 0] = proj[1, 1] = 1.0 / tan
    proj[2, 2] = -(far + near) / (far - near)
    proj[2, 3] = -2.0 * far * near / (far - near)
    proj[3, 2] = -1.0
    return proj @ view


def _set(prog: moderngl.Program, name: str, value: object) -> None:
    if name in prog:  # the GLSL compiler drops uniforms a shader does not use
        prog[name].value = value


def _column_major(m: np.ndarray) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()


def atlas_grid(m: int, max_dim: int) -> tuple[int, int]:
    """(columns, rows) of faces in the atlas: one column when it fits (zero-copy readback)."""
    return (1, 6) if 6 * m <= max_dim else (3, 2)


class CubeRenderer:
    """Owns the compiled programs; a render's buffers and targets are released after it."""

    def __init__(self, ctx: moderngl.Context | None = None) -> None:
        self.ctx = ctx or get_context()
        self.max_samples = int(self.ctx.info["GL_MAX_SAMPLES"])
        self.max_dim = min(
            int(self.ctx.info["GL_MAX_TEXTURE_SIZE"]),
            int(self.ctx.info["GL_MAX_RENDERBUFFER_SIZE"]),
        )
        self.scene_prog = self.ctx.program(
            vertex_shader=shaders.SCENE_VS, fragment_shader=shaders.SCENE_FS
        )
        self.bg_prog = self.ctx.program(
            vertex_shader=shaders.FULLSCREEN_VS, fragment_shader=shaders.BACKGROUND_FS
        )
        self.post_prog = self.ctx.program(
            vertex_shader=shaders.FULLSCREEN_VS, fragment_shader=shaders.POST_FS
        )
        self.empty_vao = self.ctx.vertex_array(self.bg_prog, [])
        self.post_vao = self.ctx.vertex_array(self.post_prog, [])

    # -- public -------------------------------------------------------------------------

    def render(self, req: RenderRequest, geometry: SceneGeometry | None = None) -> list[np.ndarray]:
        """Every level as (6, n, n, 4): uint8 sRGB for rgba8, float16 linear for rgba16f."""
        geometry = geometry if geometry is not None else build_geometry(req.scene)
        eight_bit = req.pixel == "rgba8"
        with _Scope() as scope:
            vao = self._upload(geometry, scope)
            self._set_scene_uniforms(req)
            levels = []
            for p in plan_passes(req, self.max_samples):
                # The 1x1 level of a seam-free map is the mean of all faces: average linearly.
                srgb_out = eight_bit and not (p.size == 1 and req.seam == "fov")
                level = self._render_pass(req, p, vao, scope, srgb_out)
                if req.seam == "fov":
                    average_edges(level)
                levels.append(self._finish(level, eight_bit))
            return levels

    # -- internals ----------------------------------------------------------------------

    def _upload(self, geometry: SceneGeometry, scope: _Scope) -> moderngl.VertexArray | None:
        if geometry.triangle_count == 0:
            return None
        vbo = scope.add(self.ctx.buffer(geometry.vertices.astype("f4").tobytes()))
        ibo = scope.add(self.ctx.buffer(geometry.indices.astype("u4").tobytes()))
        return scope.add(
            self.ctx.vertex_array(
                self.scene_prog,
                [
                    (
                        vbo,
                        "3f 3f 3f 3f 2f",
                        "in_pos",
                        "in_normal",
                        "in_color",
                        "in_emissive",
                        "in_rm",
                    )
                ],
                index_buffer=ibo,
                index_element_size=4,
                skip_errors=True,
            )
        )

    def _set_scene_uniforms(self, req: RenderRequest) -> None:
        scene: Scene = req.scene
        prog = self.scene_prog
        _set(prog, "u_eye", tuple(req.position))
        _set(prog, "u_ambient", tuple(scene.ambient))
        _set(prog, "u_exposure", req.exposure)
        pos = np.zeros((shaders.MAX_LIGHTS, 4), dtype="f4")
        col = np.zeros((shaders.MAX_LIGHTS, 4), dtype="f4")
        for i, light in enumerate(scene.lights):
            c = np.asarray(light.color) * light.intensity
            if isinstance(light, DirectionalLight):
                pos[i] = (*(-np.asarray(light.direction)), 0.0)
                col[i] = (*c, 0.0)
            else:
                pos[i] = (*light.position, 1.0)
                col[i] = (*c, light.range or 0.0)
        _set(prog, "u_light_count", len(scene.lights))
        if "u_light_pos" in prog:  # compiled out when unused
            prog["u_light_pos"].write(pos.tobytes())
            prog["u_light_color"].write(col.tobytes())
        bg = self.bg_prog
        bg["u_exposure"].value = req.exposure
        background = scene.background
        if isinstance(background, ColorBackground):
            kind, c0, c1, c2 = 0, background.color, (0, 0, 0), (0, 0, 0)
        elif isinstance(background, GradientBackground):
            kind, c0, c1, c2 = 1, background.zenith, background.horizon, background.ground
        else:
            kind, c0, c1, c2 = 2, (0, 0, 0), (0, 0, 0), (0, 0, 0)
        bg["u_kind"].value = kind
        bg["u_c0"].value, bg["u_c1"].value, bg["u_c2"].value = tuple(c0), tuple(c1), tuple(c2)

    def _target(self, shape: tuple[int, int], srgb: bool, samples: int, scope: _Scope):  # noqa: ANN202
        """A colour target: SRGB8_ALPHA8 (the driver encodes) or linear RGBA32F."""
        fmt = {"internal_format": GL_SRGB8_ALPHA8, "dtype": "f1"} if srgb else {"dtype": "f4"}
        if samples > 1:
            return scope.add(self.ctx.renderbuffer(shape, 4, samples=samples, **fmt))
        return scope.add(self.ctx.texture(shape, 4, **fmt))

    def _render_pass(
        self,
        req: RenderRequest,
        p: Pass,
        vao: moderngl.VertexArray | None,
        scope: _Scope,
        srgb_out: bool,
    ) -> np.ndarray:
        ctx = self.ctx
        m = p.render_size
        cols, rows = atlas_grid(m, self.max_dim)
        shape = (cols * m, rows * m)
        direct = p.k == 1 and p.msaa == 1
        # Anything filtered (MSAA resolve, box filter) stays linear float until the last step.
        color = self._target(shape, srgb_out and direct, p.msaa, scope)
        depth = scope.add(ctx.depth_renderbuffer(shape, samples=p.msaa if p.msaa > 1 else 0))
        fbo = scope.add(ctx.framebuffer(color_attachments=[color], depth_attachment=depth))
        with _srgb_writes(ctx, srgb_out and direct):
            self._draw_faces(req, p, vao, fbo, cols)
            if direct:
                return self._read(fbo, p.size, cols, rows, srgb_out)
        src = color
        if p.msaa > 1:  # resolve: averages the samples in linear light
            src = self._target(shape, False, 1, scope)
            ctx.copy_framebuffer(scope.add(ctx.framebuffer(color_attachments=[src])), fbo)
        out = scope.add(
            ctx.framebuffer(
                color_attachments=[self._target((cols * p.size, rows * p.size), srgb_out, 1, scope)]
            )
        )
        with _srgb_writes(ctx, srgb_out):
            out.use()
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.scissor = None
            ctx.viewport = (0, 0, cols * p.size, rows * p.size)
            src.use(0)
            self.post_prog["u_src"].value = 0
            self.post_prog["u_k"].value = p.k
            self.post_prog["u_exposure"].value = 1.0
            self.post_vao.render(moderngl.TRIANGLES, vertices=3)
            return self._read(out, p.size, cols, rows, srgb_out)

    def _draw_faces(
        self,
        req: RenderRequest,
        p: Pass,
        vao: moderngl.VertexArray | None,
        fbo: moderngl.Framebuffer,
        cols: int,
    ) -> None:
        ctx = self.ctx
        m = p.render_size
        fbo.use()
        ctx.scissor = None
        background = req.scene.background
        # A constant sky is just the clear colour (linear; sRGB targets encode it).
        clear = (
            tuple(req.exposure * c for c in background.color)
            if isinstance(background, ColorBackground)
            else (0.0, 0.0, 0.0)
        )
        ctx.clear(*clear, 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        bg = self.bg_prog
        bg["u_size"].value = float(m)
        bg["u_tan"].value = p.tan
        bg["u_snap"].value = float(p.k) if p.antialias else 1.0
        eye = np.asarray(req.position, dtype=np.float64)
        for face in range(6):
            x, y = (face % cols) * m, (face // cols) * m
            ctx.viewport = (x, y, m, m)
            ctx.scissor = (x, y, m, m)
            if vao is not None:
                ctx.depth_func = "<"
                self.scene_prog["u_viewproj"].write(
                    _column_major(_view_proj(face, eye, p.tan, req.near, req.far))
                )
                vao.render(moderngl.TRIANGLES)
            if not isinstance(background, ColorBackground):
                fwd, right, down = FACE_BASIS[face]
                bg["u_origin"].value = (float(x), float(y))
                bg["u_fwd"].value, bg["u_right"].value, bg["u_down"].value = (
                    tuple(fwd),
                    tuple(right),
                    tuple(down),
                )
                ctx.depth_func = "<="
                self.empty_vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.scissor = None

    def _read(
        self, fbo: moderngl.Framebuffer, n: int, cols: int, rows: int, srgb: bool
    ) -> np.ndarray:
        dtype = "f1" if srgb else "f4"
        buf = np.empty((rows * n, cols * n, 4), dtype=np.uint8 if srgb else np.float32)
        fbo.read_into(buf, viewport=(0, 0, cols * n, rows * n), components=4, dtype=dtype)
        if cols == 1:
            return buf.reshape(6, n, n, 4)
        return np.ascontiguousarray(
            buf.reshape(rows, n, cols, n, 4).transpose(0, 2, 1, 3, 4).reshape(6, n, n, 4)
        )

    @staticmethod
    def _finish(level: np.ndarray, eight_bit: bool) -> np.ndarray:
        if eight_bit:
            if level.dtype != np.uint8:
                out = linear_to_srgb8(level)
                out[..., 3] = 255
                return out
            return level
        return level.astype(np.float16)


@contextmanager
def _srgb_writes(ctx: moderngl.Context, on: bool) -> Iterator[None]:
    if on:
        ctx.enable_direct(GL_FRAMEBUFFER_SRGB)
    try:
        yield
    finally:
        if on:
            ctx.disable_direct(GL_FRAMEBUFFER_SRGB)


class _Scope:
    """Releases every GL object of one render, also when it fails."""

    def __init__(self) -> None:
        self.objects: list = []

    def add(self, obj):  # noqa: ANN001, ANN201 - any moderngl object
        self.objects.append(obj)
        return obj

    def __enter__(self) -> _Scope:
        return self

    def __exit__(self, *exc: object) -> None:
        for obj in reversed(self.objects):
            obj.release()
        self.objects.clear()


_renderer: CubeRenderer | None = None


def get_renderer() -> CubeRenderer:
    global _renderer
    if _renderer is None:
        _renderer = CubeRenderer()
    return _renderer


def render_levels(req: RenderRequest) -> list[np.ndarray]:
    return get_renderer().render(req)
