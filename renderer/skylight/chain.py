"""The bounce chain: which environment lights a request's surfaces, built bottom-up.

- Bounce 0 (`bounces: 0`): the sky as seen from the probe position, a seam-"none" cube of
  ENV_SIZE rendered with every surface drawn black in front of the background (through the
  ordinary sky pass, whatever the background), GGX-prefiltered and projected on SH9. Inside
  a closed room it is black: the sky lights nothing there.
- Bounce k >= 1: the probe of bounce k-1 taken at the same position, a request of its own
  (`bounce_request`: the same scene with `bounces` k-1 and shadow maps of at most
  BOUNCE_SHADOW_MAP_SIZE, as a GGX chain of ENV_SIZE, rgba16f, seam "none", exposure 1),
  rendered once and filtered like bounce 0, whose surfaces are lit by its own environment
  in turn.

Every environment is kept in the renderer's LRU under the bounce request's cache key, so a
request with more bounces reuses the chain an earlier one built (and a bounce probe's
own renders reuse theirs). A fixed ENV_SIZE keeps every level of the chain the same
request whatever the size of the probe that asked for it.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..cache_key import cache_key
from ..conventions import level_sizes
from ..ibl.cube import RadianceCube
from ..ibl.prefilter import prefilter_ggx
from ..ibl.sh import sh9
from ..request import RenderRequest, SkyBackground
from .environment import Environment, EnvironmentCache
from .volume import Sight, irradiance_volume, sight

if TYPE_CHECKING:
    import moderngl

    from ..render.geometry import SceneGeometry
    from ..render.gltf_scene import GpuScene

ENV_SIZE = 32  # face edge of every environment and bounce probe
# A bounce probe's texel spans 2.8 degrees: 256-texel shadow maps resolve it (8 cm over a
# 20 m scene) at a sixteenth of the default 1024's fill, which dominated a bounce's cost.
BOUNCE_SHADOW_MAP_SIZE = 256
SKY_MASK = "sky-mask:"  # key prefix of a bounce-0 environment
_MEMO_SIZE = 32
_memo: OrderedDict[tuple[Any, ...], tuple[Any, RenderRequest, str]] = OrderedDict()


# (a bounce request, its uploaded glTF scene, sky_mask) -> its level-0 faces (6, n, n, 4)
RenderFaces = Callable[[RenderRequest, "GpuScene | None", bool], np.ndarray]


@dataclass(frozen=True)
class BounceRenderer:
    """What the chain needs of the renderer that asks for an environment: a callback that
    renders a bounce probe, the GL context and the environments' LRU (no renderer import)."""

    render: RenderFaces
    ctx: moderngl.Context
    environments: EnvironmentCache


def bounce_request(req: RenderRequest, bounces: int) -> RenderRequest:
    """The probe of bounce level `bounces` for `req`: what only its radiance depends on.
    A physical sky's sun disc is left out: the sun's light is its directional light's."""
    bg = req.scene.background
    if isinstance(bg, SkyBackground) and bg.sun_disc:
        bg = bg.model_copy(update={"sun_disc": False})
    return req.model_copy(
        update={
            "size": ENV_SIZE,
            "seam": "none",
            "format": "ktx2",
            "layout": "cross-horizontal",
            "pixel": "rgba16f",
            "mipmaps": True,
            "supercompression": "none",
            "filter": "ggx",
            "samples": 1,
            "exposure": 1.0,
            "scene": req.scene.model_copy(
                update={
                    "bounces": bounces,
                    "shadow_map_size": min(req.scene.shadow_map_size, BOUNCE_SHADOW_MAP_SIZE),
                    "background": bg,
                }
            ),
        }
    )


def _bounce(req: RenderRequest, bounces: int) -> tuple[RenderRequest, str]:
    # A request's scene can be a big mesh: its canonical JSON is made once per scene object.
    memo = (id(req.scene), req.position, req.near, req.far, bounces)
    if memo in _memo and _memo[memo][0] is req.scene:
        _memo.move_to_end(memo)
        return _memo[memo][1], _memo[memo][2]
    b = bounce_request(req, bounces)
    _memo[memo] = (req.scene, b, cache_key(b))
    while len(_memo) > _MEMO_SIZE:
        _memo.popitem(last=False)
    return b, _memo[memo][2]


def environment_key(req: RenderRequest) -> str:
    """The LRU key of the environment lighting `req`'s surfaces."""
    k = req.scene.bounces
    return SKY_MASK + _bounce(req, 0)[1] if k == 0 else _bounce(req, k - 1)[1]


def has_surfaces(geometry: SceneGeometry, gltf: GpuScene | None) -> bool:
    return geometry.triangle_count > 0 or (gltf is not None and bool(gltf.opaque or gltf.blend))


def environment(
    renderer: BounceRenderer, req: RenderRequest, geometry: SceneGeometry, gltf: GpuScene | None
) -> Environment | None:
    """`req`'s environment, None when nothing would use it (no surfaces, sky_light 0)."""
    if req.scene.sky_light == 0.0 or not has_surfaces(geometry, gltf):
        return None
    k = req.scene.bounces
    b0, _ = _bounce(req, 0)
    mask = renderer.environments.get(
        SKY_MASK + _bounce(req, 0)[1], lambda: _filtered(renderer, b0, gltf, None, mask=True)
    )
    if k == 0:
        return mask
    b, key = _bounce(req, k - 1)
    build = lambda: _filtered(renderer, b, gltf, mask.sight, mask=False)  # noqa: E731
    return renderer.environments.get(key, build)


def _filtered(
    renderer: BounceRenderer,
    b: RenderRequest,
    gltf: GpuScene | None,
    at: Sight | None,
    mask: bool,
) -> Environment:
    """Render `b`'s radiance once (level 0), then renderer/ibl's GGX prefilter (levels 1..),
    SH9 and the irradiance volume of it: one render per bounce (render_ibl would draw a
    64-texel source too). `at`: what the volume's rays see at this position (the sky
    mask's), found from the sky mask itself when `mask`."""
    plain = b.model_copy(update={"mipmaps": False, "filter": "none"})
    faces = renderer.render(plain, gltf, mask).astype(np.float32)
    cube = RadianceCube(renderer.ctx, faces)
    try:
        rest = prefilter_ggx(cube, ENV_SIZE, "none")
    finally:
        cube.release()
    levels = [faces, *(np.asarray(level, dtype=np.float32) for level in rest)]
    assert len(levels) == len(level_sizes(ENV_SIZE, True))
    sh = sh9(faces)
    if mask:
        at = sight(renderer.ctx, faces[..., 3].astype(np.float64), np.asarray(b.position))
    volume = None if at is None else irradiance_volume(faces, at, sh)
    return Environment(renderer.ctx, levels, sh, volume, at)
