"""Shadow maps: one depth atlas per render, holding a tile per directional and spot light and
six tiles (a cube, one tile per face) per point light, drawn once and read by every face
and mip level of the probe. Shadows are looked up in world space, so adjacent probe faces
see the same occlusion along their shared edge and the seam guarantee is kept.

- directional: orthographic, fitted around the scene's bounds seen along the light;
- spot: perspective along the cone axis, half-angle outer_cone_angle (at most 80 degrees);
- point: a cube of six 90-degree-plus-margin perspective tiles, looked up by major axis.

Casters are drawn dilated, and the receiver is looked up offset in world units of one
shadow texel there (shadow_shaders: across the light, and towards the probe), so flat lit
surfaces have no acne and the joints of zero-thickness walls do not leak.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import moderngl
import numpy as np

from ..request import DirectionalLight, PointLight, SpotLight
from .passes import column_major, view_proj
from .shadow_casters import skipped_faces

SHADOW_UNIT = 7  # texture unit of the atlas (glTF materials use 0..4)
MAX_ATLAS_TEXELS = 64 << 20  # 256 MiB of 32-bit depth: tiles shrink to fit
MAX_SPOT_HALF_ANGLE = math.radians(80.0)
PCF_MARGIN = 3.0  # texels of a cube face rendered beyond 90 degrees, for the filter taps
NEAR_RATIO = 1e-3  # near = far * NEAR_RATIO for perspective tiles

FIT_MARGIN = 4  # empty texels around a directional tile's casters (2 + dilation): beyond, lit
Box = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Tile:
    """Where a tile sits in the atlas (texels) and the clip matrix that renders it."""

    x: int
    y: int
    size: int
    viewproj: np.ndarray  # world -> clip
    cull: bool = False  # a directional light is outside every closed object
    skip: frozenset[int] = frozenset()  # faces of the scene box whose triangles cast nothing


# Draws every caster of the tile with this clip matrix.
Draw = Callable[[bytes, Tile], None]


@dataclass
class ShadowPlan:
    """The atlas layout and what the shaders need to look a light up."""

    size: tuple[int, int]  # atlas (width, height)
    tile: int  # tile edge, texels
    tiles: list[Tile]
    uniforms: dict[str, list[list[float]]]
    groups: Any = None  # shadow_casters.CasterGroups of the request's triangles, if any
    gltf_groups: Any = None  # shadow_gltf.GltfGroups of the glTF items, if any


def _basis(fwd: np.ndarray) -> np.ndarray:
    """Rows right, up, -fwd of a view looking along `fwd`."""
    up = np.array([0.0, 1.0, 0.0]) if abs(fwd[1]) < 0.99 else np.array([1.0, 0.0, 0.0])
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    return np.array([right, np.cross(right, fwd), -fwd])


def _corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array([[(lo, hi)[k >> b & 1][b] for b in range(3)] for k in range(8)])


def _to_atlas(x: int, y: int, s: int, w: int, h: int) -> np.ndarray:
    """Clip space of a tile -> (atlas u, atlas v, depth in [0, 1], w)."""
    m = np.eye(4)
    m[0, 0], m[1, 1], m[2, 2] = 0.5 * s / w, 0.5 * s / h, 0.5
    m[0, 3], m[1, 3], m[2, 3] = (x + 0.5 * s) / w, (y + 0.5 * s) / h, 0.5
    return m


def _ortho(d: np.ndarray, casters: Box, bounds: Box, tile: int) -> tuple[np.ndarray, float]:
    """Clip matrix of a directional light's tile, and the world size of its extent: across
    the light fitted to the casters' bounds with FIT_MARGIN empty texels around them (a
    receiver outside reads an empty texel, lit), along it to every receiver's."""
    rot = _basis(d)
    c = _corners(*casters) @ rot.T
    r = _corners(*bounds) @ rot.T
    plo = np.r_[c[:, :2].min(axis=0), r[:, 2].min()]
    phi = np.r_[c[:, :2].max(axis=0), r[:, 2].max()]
    pad = 1e-3 * max(float(np.max(phi - plo)), 1e-6) + 1e-4
    plo, phi = plo - pad, phi + pad
    grow = (phi[:2] - plo[:2]) * FIT_MARGIN / max(tile - 2 * FIT_MARGIN, 1)
    plo[:2], phi[:2] = plo[:2] - grow, phi[:2] + grow
    scale = 2.0 / (phi - plo)
    m = np.eye(4)
    m[:3, :3] = rot * scale[:, None]
    m[:3, 3] = -(plo + phi) / 2 * scale
    m[2] *= -1.0  # view z is -fwd: depth grows away from the light
    return m, float(np.max(phi[:2] - plo[:2]))


def _perspective(pos: np.ndarray, fwd: np.ndarray, tan: float, near: float, far: float) -> Any:
    view = np.eye(4)
    view[:3, :3] = _basis(fwd)
    view[:3, 3] = -view[:3, :3] @ pos
    proj = np.zeros((4, 4))
    proj[0, 0] = proj[1, 1] = 1.0 / tan
    proj[2, 2] = -(far + near) / (far - near)
    proj[2, 3] = -2.0 * far * near / (far - near)
    proj[3, 2] = -1.0
    return proj @ view


def _far(pos: np.ndarray, lo: np.ndarray, hi: np.ndarray, reach: float | None) -> float:
    far = float(np.linalg.norm(_corners(lo, hi) - pos, axis=1).max()) * 1.01 + 1e-3
    return min(far, reach) if reach else far


def _layout(n_single: int, n_cube: int, tile: int, max_dim: int) -> tuple[int, int, int]:
    """(tile, columns, rows): cubes take a row of six, singles fill rows; tiles halve until
    the atlas fits the texture size and MAX_ATLAS_TEXELS."""
    while True:
        cols = max(min(max_dim // tile, 6 if n_cube else max(n_single, 1)), 1)
        rows = n_cube + math.ceil(n_single / cols)
        if (cols >= 6 or not n_cube) and rows * tile <= max_dim:
            if cols * rows * tile * tile <= MAX_ATLAS_TEXELS or tile <= 16:
                return tile, cols, rows
        tile //= 2


def plan(
    lights: Sequence[Any],
    bounds: Box | None,
    tile: int,
    max_dim: int,
    casters: Callable[[frozenset[int]], Box | None] | None = None,
) -> ShadowPlan | None:
    """The tiles of every light with `shadows` on (None when none casts, or nothing can).
    `bounds` hold every receiver; `casters(skip)` bounds what casts once the triangles on
    the box faces `skip` are left out (None: nothing; default: `bounds`)."""
    if bounds is None:
        return None
    lo, hi = bounds
    fit: dict[int, tuple[frozenset[int], Box]] = {}  # id(light) -> (skip, casters' bounds)
    for light in lights:
        if light.shadows:
            skip = skipped_faces(light, lo, hi) if casters is not None else frozenset()
            box = casters(skip) if casters is not None else bounds
            if box is not None:
                fit[id(light)] = (skip, box)
    directional = [x for x in lights if isinstance(x, DirectionalLight)]
    points = [x for x in lights if isinstance(x, PointLight)]
    spots = [x for x in lights if isinstance(x, SpotLight)]
    cast_dir = [x for x in directional if id(x) in fit]
    cast_spot = [x for x in spots if id(x) in fit]
    cast_point = [x for x in points if id(x) in fit]
    if not (cast_dir or cast_spot or cast_point):
        return None
    tile, cols, rows = _layout(len(cast_dir) + len(cast_spot), len(cast_point), tile, max_dim)
    w, h = cols * tile, rows * tile
    tiles: list[Tile] = []
    u: dict[str, list[list[float]]] = {}
    slot = [n * cols for n in range(len(cast_point))]  # cubes first, a row each
    next_single = len(cast_point) * cols

    def single() -> tuple[int, int]:
        nonlocal next_single
        i = next_single
        next_single += 1
        return (i % cols) * tile, (i // cols) * tile

    def rect(x: int, y: int) -> list[float]:
        return [x / w, y / h, (x + tile) / w, (y + tile) / h]

    for light in directional:
        mat, ext = (np.eye(4), 0.0)
        r = [0.0, 0.0, 0.0, 0.0]
        if id(light) in fit:
            x, y = single()
            skip, box = fit[id(light)]
            mat, ext = _ortho(np.asarray(light.direction, dtype=np.float64), box, bounds, tile)
            tiles.append(Tile(x, y, tile, mat, cull=True, skip=skip))
            mat, r = _to_atlas(x, y, tile, w, h) @ mat, rect(x, y)
        u.setdefault("u_dir_smat", []).append(list(mat.T.reshape(-1)))
        u.setdefault("u_dir_srect", []).append(r)
        u.setdefault("u_dir_sbias", []).append([ext / tile, 0.0])
    for spot in spots:
        mat, r, k = np.eye(4), [0.0, 0.0, 0.0, 0.0], 0.0
        if id(spot) in fit:
            x, y = single()
            pos = np.asarray(spot.position, dtype=np.float64)
            tan = math.tan(min(spot.outer_cone_angle + 2.0 / tile, MAX_SPOT_HALF_ANGLE))
            far = _far(pos, lo, hi, spot.range)
            fwd = np.asarray(spot.direction, dtype=np.float64)
            mat = _perspective(pos, fwd, tan, far * NEAR_RATIO, far)
            tiles.append(Tile(x, y, tile, mat, skip=fit[id(spot)][0]))
            mat, r, k = _to_atlas(x, y, tile, w, h) @ mat, rect(x, y), 2.0 * tan / tile
        u.setdefault("u_spot_smat", []).append(list(mat.T.reshape(-1)))
        u.setdefault("u_spot_srect", []).append(r)
        u.setdefault("u_spot_sbias", []).append([0.0, k])
    cube = iter(slot)
    for point in points:
        info, z = [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]
        if id(point) in fit:
            first = next(cube)
            x0, y0 = (first % cols) * tile, (first // cols) * tile
            pos = np.asarray(point.position, dtype=np.float64)
            tan = tile / (tile - 2.0 * PCF_MARGIN)
            far = _far(pos, lo, hi, point.range)
            near = far * NEAR_RATIO
            skip = fit[id(point)][0]
            for face in range(6):
                vp = view_proj(face, pos, tan, near, far)
                tiles.append(Tile(x0 + face * tile, y0, tile, vp, skip=skip))
            info = [x0 / w, y0 / h, tile / w, tile / h]
            # Depth of a point at distance z along the face axis: A - B / z.
            z = [far / (far - near), far * near / (far - near), tan, 2.0 * tan / tile]
        u.setdefault("u_point_sinfo", []).append(info)
        u.setdefault("u_point_sz", []).append(z)
    return ShadowPlan((w, h), tile, tiles, u)


def scene_bounds(
    positions: np.ndarray | None, gltf: tuple[Sequence[float], Sequence[float]] | None
) -> tuple[np.ndarray, np.ndarray] | None:
    """World bounds of everything that can cast (request objects and glTF items)."""
    boxes = []
    if positions is not None and len(positions):
        cols = [np.ascontiguousarray(positions[:, k]) for k in range(3)]  # fast reductions
        boxes.append((np.array([c.min() for c in cols]), np.array([c.max() for c in cols])))
    if gltf is not None and np.all(np.asarray(gltf[1]) >= np.asarray(gltf[0])):
        boxes.append((np.asarray(gltf[0]), np.asarray(gltf[1])))
    if not boxes:
        return None
    lo = np.min([b[0] for b in boxes], axis=0).astype(np.float64)
    hi = np.max([b[1] for b in boxes], axis=0).astype(np.float64)
    return lo, hi


def make_target(ctx: moderngl.Context, size: tuple[int, int]) -> tuple[Any, ...]:
    """(depth texture, framebuffer) of an atlas, kept between renders of the same size
    (allocating one costs about as much as drawing it on llvmpipe)."""
    texture = ctx.depth_texture(size)
    try:
        fbo = ctx.framebuffer(depth_attachment=texture)
    except Exception:
        texture.release()
        raise
    texture.filter = (moderngl.LINEAR, moderngl.LINEAR)  # 2x2 PCF per tap
    texture.repeat_x = texture.repeat_y = False
    return texture, fbo


class ShadowAtlas:
    """The depth atlas of one render (a reused target), drawn by `draw` callbacks per tile."""

    def __init__(
        self,
        ctx: moderngl.Context,
        p: ShadowPlan,
        draws: Sequence[Draw],
        target: tuple[Any, ...],
    ) -> None:
        self.ctx, self.plan = ctx, p
        self.texture, self.fbo = target[0], target[1]
        self.texture.compare_func = ""  # plain depth while it is drawn into
        self.fbo.use()
        ctx.scissor = None
        self.fbo.clear(depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        try:
            for t in p.tiles:
                ctx.viewport = ctx.scissor = (t.x, t.y, t.size, t.size)
                vp = column_major(t.viewproj)
                for draw in draws:
                    draw(vp, t)
        finally:  # the context outlives this render
            ctx.scissor = None
            ctx.disable(moderngl.CULL_FACE)
        self.texture.compare_func = "<="  # 1 where the receiver is at or before the caster

    def bind(self) -> None:
        self.texture.use(SHADOW_UNIT)

    def write_uniforms(self, prog: moderngl.Program) -> None:
        if "u_shadow_atlas" in prog:
            cast(moderngl.Uniform, prog["u_shadow_atlas"]).value = SHADOW_UNIT
        if "u_shadow_texel" in prog:
            w, h = self.plan.size
            cast(moderngl.Uniform, prog["u_shadow_texel"]).value = (1.0 / w, 1.0 / h)
        for name, rows in self.plan.uniforms.items():
            if name in prog:
                data = np.asarray(rows, dtype="f4").tobytes()
                cast(moderngl.Uniform, prog[name]).write(data)
