"""Issue 2 speed table: render, readback and encode times against two floors measured in
the same process on the same GL context.

floor 1: clear plus readback of six empty faces;
floor 2: the bench scene's triangles drawn per face in one draw call with a constant-colour
shader, plus readback. Both use the same one-atlas, one-readback layout as the renderer.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial
from typing import Any, cast

import moderngl
import numpy as np

from renderer.conventions import half_tangent
from renderer.demo import bench_scene
from renderer.encode.ktx2 import Supercompression, encode_ktx2
from renderer.encode.layouts import cross_horizontal
from renderer.encode.png_encode import encode_png
from renderer.render import shaders
from renderer.render.face_render import CubeRenderer, get_renderer
from renderer.render.geometry import build_geometry
from renderer.render.passes import column_major, view_proj
from renderer.request import RenderRequest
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


def interleaved_best(fns: dict[str, Callable[[], float]], repeat: int) -> dict[str, float]:
    """Best of `repeat` for each fn (each returns its own milliseconds), run in turns, so
    that every ratio compares runs made under the same load on this noisy machine."""
    for fn in fns.values():
        fn()  # warm-up
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(repeat):
        for name, fn in fns.items():
            best[name] = min(best[name], fn())
    return best


def timed(fn: Callable[[], object]) -> Callable[[], float]:
    def run() -> float:
        t = time.perf_counter()
        fn()
        return (time.perf_counter() - t) * 1e3

    return run


def png_cross(faces: np.ndarray) -> bytes:
    return encode_png(cross_horizontal(faces))


def ktx2_rgba8(levels: list[np.ndarray], supercompression: Supercompression) -> bytes:
    return encode_ktx2(levels, pixel="rgba8", supercompression=supercompression, seam="fov")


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
        self.targets: list[Any] = []

    def prepare(self, n: int, eye: np.ndarray) -> tuple[Callable[[], float], Callable[[], float]]:
        """(floor 1, floor 2) for faces of n texels, each returning its milliseconds."""
        ctx = self.ctx
        self.release_targets()
        tex = ctx.texture((n, 6 * n), 4)
        depth = ctx.depth_renderbuffer((n, 6 * n))
        fbo = ctx.framebuffer([tex], depth)
        self.targets = [fbo, depth, tex]
        buf = np.empty((6 * n, n, 4), np.uint8)
        tan = half_tangent(n, "fov")
        mvps = [column_major(view_proj(face, eye, tan, 0.05, 1000)) for face in range(6)]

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
                cast(moderngl.Uniform, self.prog["u_viewproj"]).write(mvps[face])
                self.vao.render(moderngl.TRIANGLES)
            fbo.read_into(buf, components=4)

        return timed(empty), timed(flat)

    def release_targets(self) -> None:
        for obj in self.targets:
            obj.release()
        self.targets = []

    def release(self) -> None:
        self.release_targets()
        for obj in (self.vao, self.ibo, self.vbo, self.prog):
            obj.release()


class RenderTimer:
    """Renders a request; each call returns the whole render() call's ms (draw, readback and
    the CPU work after the last readback: edge averaging, the rgba16f conversion) and keeps
    the best split (draw, readback, after)."""

    def __init__(self, renderer: CubeRenderer, req: RenderRequest) -> None:
        self.renderer, self.req = renderer, req
        self.geometry = build_geometry(req.scene, req.position, req.near)
        self.best = (float("inf"), float("inf"), float("inf"))
        self.levels: list[np.ndarray] = []

    def __call__(self) -> float:
        started = time.perf_counter()
        self.levels = self.renderer.render(self.req, self.geometry)
        total = (time.perf_counter() - started) * 1e3
        t = self.renderer.last_timings
        if total < sum(self.best):
            self.best = (t["draw_ms"], t["read_ms"], total - t["draw_ms"] - t["read_ms"])
        return total


def breakdown_scenes() -> list[tuple[str, dict[str, Any]]]:
    """The bench scene built up a part at a time: what each part costs."""
    full = bench_scene()
    constant = {"type": "color", "color": full["background"]["horizon"]}
    directional, point = full["lights"]
    return [
        ("constant sky, no lights", {**full, "background": constant, "lights": []}),
        ("gradient sky, no lights", {**full, "lights": []}),
        ("  + directional light", {**full, "lights": [directional]}),
        ("  + point light (bench scene)", full),
    ]


def breakdown(renderer: CubeRenderer, floors: Floors, n: int, repeat: int) -> list[str]:
    base = {"position": [0.0, 1.5, 0.0], "size": n}
    timers = {
        name: RenderTimer(renderer, validate_request({**base, "scene": scene}))
        for name, scene in breakdown_scenes()
    }
    _, flat = floors.prepare(n, np.asarray(base["position"]))
    best = interleaved_best({"floor 2": flat, **timers}, repeat)
    lines = [f"N = {n}: whole render call, ms and x floor 2 (interleaved, best of {repeat})"]
    for name, ms in best.items():
        lines.append(f"  {name:<32} {ms:>7.1f} {ms / best['floor 2']:>6.2f}x")
    return lines


def run(quick: bool = False, sizes: tuple[int, ...] | None = None) -> str:
    renderer = get_renderer()
    sizes = sizes or (SIZES[:3] if quick else SIZES)
    repeat = 3 if quick else 9
    base = {"position": [0.0, 1.5, 0.0], "scene": bench_scene()}
    req0 = validate_request({**base, "size": 64})
    geometry = build_geometry(req0.scene, req0.position, req0.near)
    floors = Floors(renderer.ctx, geometry.positions(), geometry.indices)
    eye = np.asarray(req0.position)
    rows = []
    for n in sizes:
        render = RenderTimer(renderer, validate_request({**base, "size": n}))
        empty, flat = floors.prepare(n, eye)
        best = interleaved_best({"render": render, "floor1": empty, "floor2": flat}, repeat)
        draw, read, after = render.best
        levels = render.levels
        faces = levels[0]
        png = best_ms(partial(png_cross, faces), repeat)
        ktx = best_ms(partial(ktx2_rgba8, levels, "none"), repeat)
        zstd = best_ms(partial(ktx2_rgba8, levels, "zstd"), repeat)
        rows.append((n, draw, read, after, png, ktx, zstd, best["floor1"], best["floor2"]))
    head = (
        f"{'N':>5} {'render':>8} {'readback':>9} {'edges':>6} {'png cross':>10} {'ktx2':>7}"
        f" {'ktx2+zstd':>10} {'floor1':>7} {'floor2':>7} {'total/floor2':>13} {'png/total':>10}"
    )
    lines = [
        f"renderer: {renderer.ctx.info['GL_RENDERER']}, {geometry.triangle_count} triangles,"
        f" milliseconds, best of {repeat}, render and floors measured in turns",
        head,
    ]
    for n, draw, read, after, png, ktx, zstd, floor1, floor2 in rows:
        total = draw + read + after
        lines.append(
            f"{n:>5} {draw:>8.1f} {read:>9.1f} {after:>6.1f} {png:>10.1f} {ktx:>7.1f}"
            f" {zstd:>10.1f} {floor1:>7.1f} {floor2:>7.1f} {total / floor2:>13.2f}"
            f" {png / total:>10.2f}"
        )
    for n in [m for m in (256, 1024) if m in sizes]:
        lines += ["", *breakdown(renderer, floors, n, repeat)]
    floors.release()
    return "\n".join(lines)


if __name__ == "__main__":
    print(run())
