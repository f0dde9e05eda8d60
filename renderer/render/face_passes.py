"""The face renderer's passes: the scene upload, reusable render targets, drawing a group of
faces into one column atlas, its MSAA resolve and box filter, and the readback."""

from __future__ import annotations

import time
from typing import Any, cast

import moderngl
import numpy as np

from ..conventions import FACE_BASIS
from ..encode.srgb import linear_to_srgb8
from ..request import ColorBackground, RenderRequest
from .geometry import SceneGeometry
from .gl_cache import GLCache, Scope
from .gl_state import GL_SRGB8_ALPHA8, set_uniform, srgb_writes, uniform
from .gltf_draw import frustum_planes
from .passes import Pass, column_major, texel_bytes, view_proj
from .renderer_programs import RendererPrograms
from .scene_draw import VERTEX_FORMAT, Drawables, SceneDraw


class FacePasses(RendererPrograms):
    """CubeRenderer's pass methods (CubeRenderer.__init__ sets what they use)."""

    targets: GLCache
    post_prog: moderngl.Program
    post_vao: moderngl.VertexArray
    last_timings: dict[str, float]
    _mark: float

    def _upload(
        self, geometry: SceneGeometry, prog: moderngl.Program, scope: Scope
    ) -> SceneDraw | None:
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
        return SceneDraw(vao, geometry.one_sided, len(geometry.indices))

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

    def _render_faces(
        self,
        req: RenderRequest,
        p: Pass,
        scene: Drawables,
        srgb_out: bool,
        faces: tuple[int, ...],
    ) -> np.ndarray:
        """`faces` drawn into one column atlas, filtered and read back: (len(faces), n, n, 4)."""
        ctx = self.ctx
        m, g = p.render_size, len(faces)
        direct = p.k == 1 and p.msaa == 1
        fbo = self._target((m, g * m), srgb_out and direct, p.msaa, depth=True)
        with srgb_writes(ctx, srgb_out and direct):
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
        with srgb_writes(ctx, srgb_out):
            out.use()
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.scissor = None
            ctx.viewport = (0, 0, p.size, g * p.size)
            cast(moderngl.Texture, src.color_attachments[0]).use(0)
            set_uniform(self.post_prog, "u_src", 0)
            set_uniform(self.post_prog, "u_k", p.k)
            self.post_vao.render(moderngl.TRIANGLES, vertices=3)
            return self._read(out, p.size, g, srgb_out)

    def _draw_faces(
        self,
        req: RenderRequest,
        p: Pass,
        scene: Drawables,
        fbo: moderngl.Framebuffer,
        faces: tuple[int, ...],
    ) -> None:
        ctx = self.ctx
        m = p.render_size
        fbo.use()
        ctx.scissor = None
        ctx.disable(moderngl.CULL_FACE)  # only SceneDraw turns it on, for its first range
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
                uniform(objects.vao.program, "u_viewproj").write(vp)
                objects.draw(ctx)
            planes = frustum_planes(fwd, right, down, p.tan)
            if gltf is not None:
                gltf.set_view(vp)
                gltf.draw_opaque(eye, planes)
            if sky is not None and sky_vao is not None:
                set_uniform(sky, "u_origin", (float(x), float(y)))
                for name, axis in (("u_fwd", fwd), ("u_right", right), ("u_down", down)):
                    set_uniform(sky, name, tuple(axis))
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


def finish_level(level: np.ndarray, eight_bit: bool) -> np.ndarray:
    if not eight_bit:
        return level.astype(np.float16)
    if level.dtype == np.uint8:
        return level
    out = linear_to_srgb8(level)
    out[..., 3] = 255
    return out
