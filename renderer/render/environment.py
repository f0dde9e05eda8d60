"""Uploaded environment images on the GPU, for the sky pass: an equirect as a 2D float
texture (wrapping in longitude), cube layouts as a float cube map; kept in a byte-bounded
LRU keyed by image id (the content hash, so an entry never goes stale)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np

from ..images import Environment
from ..request import ImageBackground
from .gl_cache import GLCache

ENV_UNIT = 8  # texture unit of the sky image (glTF materials use 0..4, shadows 7)
DEFAULT_ENVIRONMENT_BYTES = 1 << 30


@dataclass(frozen=True)
class EnvironmentTexture:
    texture: moderngl.Texture | moderngl.TextureCube
    layout: str  # "equirect" or a cube layout
    size: int  # equirect height or face edge
    # Equirect: the mean of the top and bottom rows, the value at each pole.
    poles: tuple[tuple[float, ...], tuple[float, ...]] = ((0.0,) * 3, (0.0,) * 3)
    black: bool = False  # every texel 0: the sky lights nothing (renderer/skylight/skip.py)

    @property
    def kind(self) -> str:
        return "equirect" if self.layout == "equirect" else "cube"

    def release(self) -> None:
        self.texture.release()


def _upload(ctx: moderngl.Context, env: Environment) -> EnvironmentTexture:
    data = np.ascontiguousarray(env.pixels, dtype=np.float32)
    black = not np.any(data)
    if env.layout == "equirect":
        h, w = data.shape[:2]
        tex = ctx.texture((w, h), 3, data.tobytes(), dtype="f4")  # row 0 (the top) at v = 0
        tex.repeat_x, tex.repeat_y = True, False  # longitude wraps; latitude clamps at poles
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        poles = (_mean(data[0]), _mean(data[-1]))
        return EnvironmentTexture(tex, env.layout, h, poles, black)
    n = data.shape[1]
    cube = ctx.texture_cube((n, n), 3, dtype="f4")
    for f in range(6):  # our faces are GL's faces, top row first (README Conventions)
        cube.write(f, data[f].tobytes())
    cube.filter = (moderngl.LINEAR, moderngl.LINEAR)
    return EnvironmentTexture(cube, env.layout, n, black=black)


def _mean(row: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in row.astype(np.float64).mean(axis=0))


class SkyImageCache:
    def __init__(self, ctx: moderngl.Context, max_bytes: int = DEFAULT_ENVIRONMENT_BYTES):
        self.ctx = ctx
        self.textures = GLCache(capacity=1 << 30, max_bytes=max_bytes, keep=1)

    def load(self, image_id: str, read: Callable[[], Environment]) -> bool:
        """Make sure `image_id` is on the GPU (`read` decodes it on a miss); True on a hit."""
        hit = image_id in self.textures.items
        if not hit:
            env = read()
            self.textures.get(image_id, lambda: (_upload(self.ctx, env),), env.nbytes)
        else:
            self.textures.get(image_id, lambda: ())
        return hit

    def require(self, image_id: str) -> EnvironmentTexture:
        entry = self.textures.items.get(image_id)
        if not entry:  # never silently without the image
            raise ValueError(
                "background.image names an image: load it first (renderer.pipeline does)"
            )
        tex: EnvironmentTexture = entry[0]
        return tex

    def trim(self) -> None:
        self.textures.trim()

    def clear(self) -> None:
        self.textures.clear()


def sky_uniforms(bg: ImageBackground, tex: EnvironmentTexture) -> dict[str, Any]:
    """Uniforms of the image sky: rotation (cos, sin), intensity, the lookup correction."""
    angle = math.radians(bg.rotation)
    # A seam 'fov' face's edge texel centres lie on the cube edges: scaling the minor
    # components by (N-1)/N lands every direction on the texel GL's cube map holds for it.
    k = (tex.size - 1) / tex.size if tex.kind == "cube" and bg.seam == "fov" else 1.0
    return {
        "u_env": ENV_UNIT,
        "u_rot": (math.cos(angle), math.sin(angle)),
        "u_intensity": bg.intensity,
        "u_env_k": k,
        "u_env_rows": float(tex.size),
        "u_pole_top": tex.poles[0],
        "u_pole_bottom": tex.poles[1],
    }
