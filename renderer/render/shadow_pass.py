"""The shadow atlas of one render: which tiles the lights need (shadows.plan) for the
request's objects and the glTF scene, and the depth draw of both into a reused target."""

from __future__ import annotations

from typing import Any, cast

import moderngl
import numpy as np

from ..request import RenderRequest
from . import shadows
from .geometry import SceneGeometry
from .gl_cache import GLCache, Scope
from .gltf_scene import GpuScene
from .gltf_shaders import FLOATS_PER_VERTEX as GLTF_FLOATS_PER_VERTEX
from .shadow_casters import CasterGroups, group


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
    pts = geometry.positions() if geometry.triangle_count else None
    bounds = shadows.scene_bounds(pts, box)
    if bounds is None or not any(light.shadows for light in lights):
        return None
    groups = None
    if pts is not None:
        groups = group(pts, geometry.indices, geometry.one_sided, *bounds)
    gltf_box = None if box is None else (np.asarray(box[0]), np.asarray(box[1]))

    def casters(skip: frozenset[int]) -> shadows.Box | None:
        mine = groups.caster_bounds(skip) if groups is not None else None
        boxes = [b for b in (mine, gltf_box) if b is not None]
        if not boxes:
            return None
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    p = shadows.plan(lights, bounds, req.scene.shadow_map_size, max_dim, casters)
    if p is not None:
        p.groups = groups
    return p


def draw_atlas(
    ctx: moderngl.Context,
    prog: moderngl.Program,
    targets: GLCache,
    p: shadows.ShadowPlan,
    geometry: SceneGeometry,
    gltf: GpuScene | None,
    scope: Scope,
) -> shadows.ShadowAtlas:
    """Depth of every opaque and masked surface (blended ones cast nothing) per tile, but
    for the triangles a tile's light cannot shadow anything with (shadow_casters);
    `prog` draws positions only (shaders.FLAT_VS + DEPTH_FS)."""
    draws: list[shadows.Draw] = []
    viewproj = cast(moderngl.Uniform, prog["u_viewproj"])
    for vao, ranges in _casters(ctx, prog, geometry, gltf, p.groups, scope):

        def draw(vp: bytes, tile: shadows.Tile, vao: Any = vao, ranges: Any = ranges) -> None:
            viewproj.write(vp)
            for g, first, count, closed in ranges:
                if g in tile.skip:
                    continue
                if closed and tile.cull:  # their faces turned away are hidden anyway
                    ctx.enable(moderngl.CULL_FACE)
                    vao.render(moderngl.TRIANGLES, vertices=count, first=first)
                    ctx.disable(moderngl.CULL_FACE)
                else:
                    vao.render(moderngl.TRIANGLES, vertices=count, first=first)

        draws.append(draw)
    w, h = p.size
    target = targets.get(p.size, lambda: shadows.make_target(ctx, p.size), nbytes=4 * w * h)
    return shadows.ShadowAtlas(ctx, p, draws, target)


Ranges = tuple[tuple[int, int, int, bool], ...]  # (group, first index, count, closed)


def _casters(
    ctx: moderngl.Context,
    prog: moderngl.Program,
    geometry: SceneGeometry,
    gltf: GpuScene | None,
    groups: CasterGroups | None,
    scope: Scope,
) -> list[tuple[Any, Ranges]]:
    """(vertex array of positions, its index ranges) of the request's objects and the glTF
    scene."""
    out = []
    if geometry.triangle_count and groups is not None:
        vbo = scope.add(ctx.buffer(geometry.positions().astype("f4").tobytes()))
        ibo = scope.add(ctx.buffer(groups.indices.tobytes()))
        out.append((_vao(ctx, prog, vbo, ibo, 12, scope), groups.ranges))
    if gltf is not None and gltf.opaque:
        # Opaque and masked ranges come first in the index buffer, back to back.
        count = sum(r.count for r in gltf.opaque)
        vao = _vao(ctx, prog, gltf.vbo, gltf.ibo, 4 * GLTF_FLOATS_PER_VERTEX, scope)
        out.append((vao, ((-1, 0, count, False),)))
    return out


def _vao(
    ctx: moderngl.Context, prog: moderngl.Program, vbo: Any, ibo: Any, stride: int, scope: Scope
) -> Any:
    fmt = f"3f {stride - 12}x" if stride > 12 else "3f"
    return scope.add(
        ctx.vertex_array(prog, [(vbo, fmt, "in_pos")], index_buffer=ibo, index_element_size=4)
    )
