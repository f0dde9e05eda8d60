"""Issue 2 speed table: render, readback and encode times against two floors measured in
the same process on the same GL context.

floor 1: clear plus readback of six empty faces;
floor 2: the bench scene's triangles drawn per face in one draw call with a constant-colour
shader, plus readback. Both use the same one-atlas, one-readback layout as the renderer.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import moderngl
import numpy as np

from renderer.conventions import half_tangent
from renderer.demo import bench_scene
from renderer.encode.ktx2 import encode_ktx2
from renderer.encode.layouts import cross_horizontal
from renderer.encode.png_encode import encode_png
from renderer.render import shaders
from renderer.render.face_render import column_major, get_renderer, view_proj
from renderer.render.geometry import build_geometry
from renderer.validate import validate_request

SIZES = (64, 128, 256, 512, 1024)


def best_ms(fn: Callable[[], object], repeat: int) -> float:
    fn()  # warm-up: allocations, shader compiles
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best * 1e3


class Floors:
    """The two floors, on the renderer's own context."""

    def __init__(self, ctx: moderngl.Context, positions: np.ndarray, indices: np.ndarray) -> None:
        self.ctx = ctx
        self.prog = ctx.program(vertex_shader=shaders.FLAT_VS, fragment_shader=shaders.FLAT_FS)
        self.vbo = ctx.buffer(positions.astype("f4").tobytes())
        self.ibo = ctx.buffer(indices.astype("u4").tobytes())
        self.vao = ctx.vertex_array(
            self.prog, [(self.vbo, "3f", "in_pos")], index_buffer=self.ibo, index_element_size=4
        )

    def run(self, n: int, eye: np.ndarray, repeat: int) -> tuple[float, float]:
        ctx = self.ctx
        tex = ctx.texture((n, 6 * n), 4)
        depth = ctx.depth_renderbuffer((n, 6 * n))
        fbo = ctx.framebuffer([tex], depth)
        buf = np.empty((6 * n, n, 4), np.uint8)
        tan = half_tangent(n, "fov")

        def empty() -> None:
            fbo.use()
            ctx.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            fbo.read_into(buf, components=4)

        def flat() -> None:
            fbo.use()
            ctx.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
            for face in range(6):
                ctx.viewport = (0, face * n, n, n)
                self.prog["u_viewproj"].write(column_major(view_proj(face, eye, tan, 0.05, 1000)))
                self.vao.render(moderngl.TRIANGLES)
            fbo.read_into(buf, components=4)

        result = best_ms(empty, repeat), best_ms(flat, repeat)
        for obj in (fbo, depth, tex):
            obj.release()
        return result

    def release(self) -> None:
        for obj in (self.vao, self.ibo, self.vbo, self.prog):
            obj.release()


def run(quick: bool = False) -> str:
    renderer = get_renderer()
    sizes = SIZES[:3] if quick else SIZES
    repeat = 3 if quick else 7
    base = {"position": [0.0, 1.5, 0.0], "scene": bench_scene()}
    req0 = validate_request({**base, "size": 64})
    geometry = build_geometry(req0.scene)
    floors = Floors(renderer.ctx, geometry.positions(), geometry.indices)
    eye = np.asarray(req0.position)
    rows = []
    for n in sizes:
        req = validate_request({**base, "size": n})
        draw = read = float("inf")
        levels: list[np.ndarray] = []
        renderer.render(req, geometry)
        for _ in range(repeat):
            levels = renderer.render(req, geometry)
            timings = renderer.last_timings
            if timings["draw_ms"] + timings["read_ms"] < draw + read:
                draw, read = timings["draw_ms"], timings["read_ms"]
        faces = levels[0]
        png = best_ms(lambda f=faces: encode_png(cross_horizontal(f)), repeat)
        ktx = best_ms(
            lambda lv=levels: encode_ktx2(lv, pixel="rgba8", supercompression="none", seam="fov"),
            repeat,
        )
        zstd = best_ms(
            lambda lv=levels: encode_ktx2(lv, pixel="rgba8", supercompression="zstd", seam="fov"),
            repeat,
        )
        empty, flat = floors.run(n, eye, repeat)
        rows.append((n, draw, read, png, ktx, zstd, empty, flat))
    floors.release()
    head = (
        f"{'N':>5} {'render':>8} {'readback':>9} {'png cross':>10} {'ktx2':>7} {'ktx2+zstd':>10}"
        f" {'floor1':>7} {'floor2':>7} {'(r+rb)/floor2':>14} {'png/render':>11}"
    )
    lines = [
        f"renderer: {renderer.ctx.info['GL_RENDERER']}, {geometry.triangle_count} triangles,"
        " milliseconds, best of " + str(repeat),
        head,
    ]
    for n, draw, read, png, ktx, zstd, empty, flat in rows:
        lines.append(
            f"{n:>5} {draw:>8.1f} {read:>9.1f} {png:>10.1f} {ktx:>7.1f} {zstd:>10.1f}"
            f" {empty:>7.1f} {flat:>7.1f} {(draw + read) / flat:>14.2f}"
            f" {png / draw:>11.2f}"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(run())
