"""The shadow atlas of one render: which tiles the lights need (shadows.plan) for the
request's objects and the glTF scene, and the depth draw of both into a reused target."""

from __future__ import annotations

from typing import Any, cast

import moderngl

from ..request import RenderRequest
from . import shadows
from .geometry import SceneGeometry
from .gl_cache import GLCache, Scope
from .gltf_scene import GpuScene
from .gltf_shaders import FLOATS_PER_VERTEX as GLTF_FLOATS_PER_VERTEX


def plan(
    req: RenderRequest,
    geometry: SceneGeometry,
    gltf: GpuScene | None,
    lights: list[Any],
    max_dim: int,
) -> shadows.ShadowPlan | None:
    box = None
    if gltf is not None and gltf.opaque:
        box = (gltf.imported.bounds_min, gltf.imported.bounds_max)
    pts = geometry.vertices[:, :3] if geometry.triangle_count else None
    bounds = shadows.scene_bounds(pts, box)
    return shadows.plan(lights, bounds, req.scene.shadow_map_size, max_dim)


def draw_atlas(
    ctx: moderngl.Context,
    prog: moderngl.Program,
    targets: GLCache,
    p: shadows.ShadowPlan,
    geometry: SceneGeometry,
    gltf: GpuScene | None,
    scope: Scope,
) -> shadows.ShadowAtlas:
    """Depth of every opaque and masked surface (blended ones cast nothing) per tile;
    `prog` draws positions only (shaders.FLAT_VS + DEPTH_FS)."""
    draws: list[shadows.Draw] = []
    viewproj = cast(moderngl.Uniform, prog["u_viewproj"])
    for vbo, ibo, stride, count, closed in _casters(ctx, geometry, gltf, scope):
        vao = scope.add(
            ctx.vertex_array(
                prog,
                [(vbo, f"3f {stride - 12}x", "in_pos")],
                index_buffer=ibo,
                index_element_size=4,
            )
        )

        def draw(
            vp: bytes, cull: bool, vao: Any = vao, count: int = count, closed: int = closed
        ) -> None:
            viewproj.write(vp)
            first = closed if cull else 0
            if first:  # closed objects: their faces turned away are hidden anyway
                ctx.enable(moderngl.CULL_FACE)
                vao.render(moderngl.TRIANGLES, vertices=first)
                ctx.disable(moderngl.CULL_FACE)
            vao.render(moderngl.TRIANGLES, vertices=count - first, first=first)

        draws.append(draw)
    w, h = p.size
    target = targets.get(p.size, lambda: shadows.make_target(ctx, p.size), nbytes=4 * w * h)
    return shadows.ShadowAtlas(ctx, p, draws, target)


def _casters(
    ctx: moderngl.Context, geometry: SceneGeometry, gltf: GpuScene | None, scope: Scope
) -> list[tuple[moderngl.Buffer, moderngl.Buffer, int, int, int]]:
    """(vertices, indices, stride, index count, leading indices of closed objects)."""
    out = []
    if geometry.triangle_count:
        vbo = scope.add(ctx.buffer(geometry.vertices.astype("f4").tobytes()))
        ibo = scope.add(ctx.buffer(geometry.indices.astype("u4").tobytes()))
        stride = 4 * geometry.vertices.shape[1]
        out.append((vbo, ibo, stride, len(geometry.indices), geometry.one_sided))
    if gltf is not None and gltf.opaque:
        # Opaque and masked ranges come first in the index buffer, back to back.
        count = sum(r.count for r in gltf.opaque)
        out.append((gltf.vbo, gltf.ibo, 4 * GLTF_FLOATS_PER_VERTEX, count, 0))
    return out
