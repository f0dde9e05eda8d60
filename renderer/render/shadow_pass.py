"""The shadow atlas of one render: which tiles the lights need (shadows.plan) for the
request's objects and the glTF scene, and the depth draw of both into a target of its own
(kept by shadow_cache.ShadowMaps for the next probe of the scene)."""

from __future__ import annotations

import weakref
from typing import Any, cast

import moderngl
import numpy as np

from ..request import RenderRequest
from . import shadow_gltf, shadows
from .geometry import SceneGeometry
from .gl_cache import Scope
from .gltf_scene import GpuScene
from .shaders import DEPTH_FS, FLAT_VS
from .shadow_cache import ShadowMaps
from .shadow_casters import CasterGroups, group
from .shadow_shaders import DILATE, DILATE_GS


def plan(
    req: RenderRequest,
    geometry: SceneGeometry,
    gltf: GpuScene | None,
    lights: list[Any],
    max_dim: int,
) -> shadows.ShadowPlan | None:
    box = None
    if gltf is not None and shadow_gltf.casts(gltf):
        box = (gltf.imported.bounds_min, gltf.imported.bounds_max)
    pts = geometry.positions() if geometry.triangle_count else None
    bounds = shadows.scene_bounds(pts, box)
    if bounds is None or not any(light.shadows for light in lights):
        return None
    groups = None
    if pts is not None:
        groups = group(pts, geometry.indices, geometry.one_sided, *bounds)
    items = None
    if gltf is not None and box is not None:
        items = shadow_gltf.GltfGroups(gltf, *bounds)

    def casters(skip: frozenset[int]) -> shadows.Box | None:
        mine = groups.caster_bounds(skip) if groups is not None else None
        theirs = items.bounds(skip) if items is not None else None
        boxes = [b for b in (mine, theirs) if b is not None]
        if not boxes:
            return None
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    p = shadows.plan(lights, bounds, req.scene.shadow_map_size, max_dim, casters)
    if p is not None:
        p.groups, p.gltf_groups = groups, items
    return p


def draw_atlas(
    ctx: moderngl.Context,
    maps: ShadowMaps,
    p: shadows.ShadowPlan,
    geometry: SceneGeometry,
    gltf: GpuScene | None,
    scope: Scope,
) -> shadows.ShadowAtlas:
    """Depth of every surface that casts (request objects; glTF items as shadow_gltf says)
    per tile, but for the triangles a tile's light cannot shadow anything with
    (shadow_casters), dilated by shadow_shaders.DILATE texels."""
    draws: list[shadows.Draw] = []
    prog = dilating_program(ctx)
    cast(moderngl.Uniform, prog["u_dilate"]).value = (2.0 / p.tile, 2.0 / p.tile)
    cast(moderngl.Uniform, prog["u_texels"]).value = DILATE
    viewproj = cast(moderngl.Uniform, prog["u_viewproj"])
    if geometry.triangle_count and p.groups is not None:
        vao = _request_casters(ctx, prog, geometry, scope)
        groups: CasterGroups = p.groups
        runs: dict[frozenset[int], list[tuple[int, int, bool]]] = {}

        def draw(vp: bytes, tile: shadows.Tile) -> None:
            viewproj.write(vp)
            if tile.skip not in runs:
                runs[tile.skip] = groups.ranges(tile.skip)
            for first, count, closed in runs[tile.skip]:
                if closed and tile.cull:  # their faces turned away are hidden anyway
                    ctx.enable(moderngl.CULL_FACE)
                    vao.render(moderngl.TRIANGLES, vertices=count, first=first)
                    ctx.disable(moderngl.CULL_FACE)
                else:
                    vao.render(moderngl.TRIANGLES, vertices=count, first=first)

        draws.append(draw)
    if gltf is not None and p.gltf_groups is not None:
        items = shadow_gltf.GltfCasters(ctx, prog, gltf, p.gltf_groups, scope)
        draws.append(items.draw)
    # A target of its own (pooled, else new): the atlas outlives this render in `maps`.
    target = maps.target(p.size, lambda: shadows.make_target(ctx, p.size))
    try:
        return shadows.ShadowAtlas(ctx, p, draws, target)
    except Exception:
        for obj in reversed(target):
            obj.release()
        raise


def _request_casters(
    ctx: moderngl.Context, prog: moderngl.Program, geometry: SceneGeometry, scope: Scope
) -> Any:
    """A vertex array of the request's positions and indices."""
    vbo = scope.add(ctx.buffer(geometry.positions().astype("f4").tobytes()))
    ibo = scope.add(ctx.buffer(geometry.indices.astype("u4").tobytes()))
    return scope.add(
        ctx.vertex_array(prog, [(vbo, "3f", "in_pos")], index_buffer=ibo, index_element_size=4)
    )


_programs: weakref.WeakKeyDictionary[moderngl.Context, moderngl.Program] = (
    weakref.WeakKeyDictionary()
)


def dilating_program(ctx: moderngl.Context) -> moderngl.Program:
    """Positions only, each triangle dilated (one per context, kept: a compile costs tens of
    milliseconds on llvmpipe)."""
    prog = _programs.get(ctx)
    if prog is None:
        prog = ctx.program(
            vertex_shader=FLAT_VS, geometry_shader=DILATE_GS, fragment_shader=DEPTH_FS
        )
        _programs[ctx] = prog
    return prog
