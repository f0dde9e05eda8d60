"""An environment on the GPU: the GGX-prefiltered cube (level 0 the radiance itself, level L
at roughness L / (levels - 1)), SH9 irradiance, and the split-sum table; and the renderer's
LRU of them, keyed by the bounce request's cache key, with a record of hits and misses."""

from __future__ import annotations

import ctypes
import math
import os
from collections import deque
from collections.abc import Callable
from functools import lru_cache
from typing import Any, Literal, cast

import moderngl
import numpy as np

from ..ibl.dfg import dfg_lut
from ..ibl.sh import C0, C1, C2, C20, C22
from ..render.gl_cache import GLCache
from .glsl import DFG_UNIT, ENV_UNIT, VOLUME_UNIT
from .volume import Sight, Volume

DFG_SIZE = 64
MAX_ENVIRONMENTS = 32  # a 32-texel chain is about 64 KiB
# Per SH coefficient: the clamped cosine's band factor (pi, 2pi/3, pi/4; Ramamoorthi &
# Hanrahan 2001) times the basis constant, so that E(n) = sum coefficient_i * polynomial_i(n).
_BAND = np.array([math.pi] + [2.0 * math.pi / 3.0] * 3 + [math.pi / 4.0] * 5)
_BASIS = np.array([C0, C1, C1, C1, C2, C2, C20, C2, C22])
GL_TEXTURE_CUBE_MAP_POSITIVE_X, GL_RGBA, GL_FLOAT = 0x8515, 0x1908, 0x1406


@lru_cache(maxsize=1)
def _tex_sub_image() -> Any:
    """glTexSubImage2D, which moderngl's TextureCube.write lacks for mip levels other than 0
    (looked up through the context's loader, as render/gl_samplers.py does)."""
    if os.environ.get("CUBEPROBE_GL_BACKEND", "egl") == "egl":
        lookup = ctypes.CDLL("libEGL.so.1").eglGetProcAddress
    else:
        lookup = ctypes.CDLL("libGL.so.1").glXGetProcAddressARB
    lookup.restype, lookup.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
    addr = lookup(b"glTexSubImage2D")
    if not addr:
        raise RuntimeError("OpenGL entry point glTexSubImage2D is missing")
    u, i = ctypes.c_uint, ctypes.c_int
    return ctypes.CFUNCTYPE(None, u, i, i, i, i, i, u, u, ctypes.c_void_p)(addr)


def irradiance_coefficients(sh: np.ndarray) -> np.ndarray:
    """(9, 3) radiance SH (renderer/ibl/sh.py) -> what the shader's u_env_sh holds."""
    return (np.asarray(sh, dtype=np.float64) * (_BAND * _BASIS)[:, None]).astype(np.float32)


class Environment:
    """Linear (6, n, n, 4) levels of a seam-"none" GGX chain and their radiance SH9."""

    def __init__(
        self,
        ctx: moderngl.Context,
        levels: list[np.ndarray],
        sh: np.ndarray,
        volume: Volume | None = None,
        sight: Sight | None = None,
    ) -> None:
        n = int(levels[0].shape[1])
        self.sight = sight  # what a sky mask's volume rays see (volume.py), for the bounces
        if len(levels) != int(math.log2(n)) + 1:
            raise ValueError("an environment needs the whole chain down to 1x1")
        self.texture = ctx.texture_cube((n, n), 4, dtype="f4")
        try:
            for f in range(6):
                self.texture.write(f, np.ascontiguousarray(levels[0][f], dtype=np.float32))
            self.texture.build_mipmaps()  # allocates the chain; levels 1.. are replaced
            self.texture.use(ENV_UNIT)
            upload = _tex_sub_image()
            for level, faces in enumerate(levels[1:], start=1):
                m = int(faces.shape[1])
                for f in range(6):
                    data = np.ascontiguousarray(faces[f, ..., :4], dtype=np.float32)
                    target = GL_TEXTURE_CUBE_MAP_POSITIVE_X + f
                    upload(target, level, 0, 0, m, m, GL_RGBA, GL_FLOAT, data.ctypes.data)
            self.texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        except Exception:
            self.texture.release()
            raise
        self.lod_max = float(len(levels) - 1)
        self.sh = irradiance_coefficients(sh)
        if volume is None:  # the probe's own irradiance everywhere
            volume = Volume(np.broadcast_to(sh, (2, 2, 2, 9, 3)), np.zeros(3), np.ones(3))
        coeffs = irradiance_coefficients(volume.sh.reshape(-1, 9, 3))
        dims = volume.sh.shape[:3]
        # (9 * nz, ny, nx, 3): x fastest, one slab of nz layers per coefficient
        slabs = coeffs.reshape(*dims, 9, 3).transpose(3, 2, 1, 0, 4)
        data = np.ascontiguousarray(slabs.reshape(9 * dims[2], dims[1], dims[0], 3))
        self.volume = ctx.texture3d((dims[0], dims[1], 9 * dims[2]), 3, data.tobytes(), dtype="f4")
        self.volume.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.volume.repeat_x = self.volume.repeat_y = self.volume.repeat_z = False
        span = np.maximum(volume.hi - volume.lo, 1e-6)
        self.volume_uniforms = {
            "u_vol_lo": tuple(float(x) for x in volume.lo),
            "u_vol_scale": tuple(float(x) for x in (np.array(dims) - 1) / span),
            "u_vol_dims": tuple(float(x) for x in dims),
            "u_vol_bias": volume.bias,
        }
        self.nbytes = sum(int(level[..., :4].size) * 4 for level in levels) + data.nbytes

    def release(self) -> None:
        self.texture.release()
        self.volume.release()


class EnvironmentCache:
    """The renderer's environments by key (the bounce request's cache key), and `history`:
    (key, "hit" | "miss") of every lookup, newest last, for tests and the render log."""

    def __init__(self, ctx: moderngl.Context, capacity: int = MAX_ENVIRONMENTS) -> None:
        self.ctx = ctx
        self.items = GLCache(capacity=capacity, keep=1)
        self.history: deque[tuple[str, Literal["hit", "miss"]]] = deque(maxlen=256)
        self._dfg: moderngl.Texture | None = None

    def get(self, key: str, build: Callable[[], Environment]) -> Environment:
        hit = key in self.items.items
        self.history.append((key, "hit" if hit else "miss"))
        return cast(Environment, self.items.get(key, lambda: (build(),))[0])

    def dfg(self) -> moderngl.Texture:
        """The split-sum table as a texture, made once."""
        if self._dfg is None:
            lut = np.ascontiguousarray(dfg_lut(DFG_SIZE), dtype=np.float32)
            tex = self.ctx.texture((DFG_SIZE, DFG_SIZE), 2, lut.tobytes(), dtype="f4")
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            self._dfg = tex
        return self._dfg

    def bind(self, env: Environment) -> None:
        env.texture.use(ENV_UNIT)
        env.volume.use(VOLUME_UNIT)
        self.dfg().use(DFG_UNIT)

    def write_uniforms(self, prog: moderngl.Program, env: Environment, sky_light: float) -> None:
        values: dict[str, Any] = {"u_env": ENV_UNIT, "u_dfg": DFG_UNIT, "u_env_lod": env.lod_max}
        values.update(u_sky_light=sky_light, u_vol=VOLUME_UNIT, **env.volume_uniforms)
        for name, value in values.items():
            if name in prog:
                cast(moderngl.Uniform, prog[name]).value = value

    def clear(self) -> None:
        self.items.clear()
        if self._dfg is not None:
            self._dfg.release()
            self._dfg = None
