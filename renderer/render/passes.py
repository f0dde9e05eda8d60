"""The passes of a render: one per mip level, each (face size, tan(fov/2), supersampling,
MSAA samples), the face cameras, and how many faces one render target holds."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..conventions import FACE_BASIS, half_tangent, level_sizes
from ..request import RenderRequest

MAX_SUPERSAMPLE = 16
MAX_TARGET_BYTES = 1 << 30  # colour + depth of one render target


@dataclass(frozen=True)
class Pass:
    size: int  # output face edge
    tan: float  # tan(fov / 2)
    k: int  # supersampling factor per axis
    msaa: int  # hardware samples
    antialias: bool = False  # supersampling stands in for MSAA: shade the sky once per texel

    @property
    def render_size(self) -> int:
        return self.size * self.k


def plan_passes(req: RenderRequest, max_samples: int) -> list[Pass]:
    passes = []
    for level, n in enumerate(level_sizes(req.size, req.mipmaps)):
        tan = half_tangent(n, req.seam) if n >= 2 else 1.0
        if level == 0:
            msaa = min(req.samples, max_samples) if req.samples > 1 else 1
            # Samples the driver lacks are made up by supersampling.
            k = math.ceil(math.sqrt(req.samples / msaa)) if req.samples > msaa else 1
            passes.append(Pass(n, tan, k, msaa, antialias=k > 1))
        else:
            k = min(2**level, MAX_SUPERSAMPLE, max(1, req.size // n))
            passes.append(Pass(n, tan, k, 1))
    return passes


def view_proj(face: int, eye: np.ndarray, tan: float, near: float, far: float) -> np.ndarray:
    fwd, right, down = FACE_BASIS[face]
    # GL's window y grows upwards while faces are stored top row first: the camera's
    # "up" is the face's "down", so a plain glReadPixels yields rows in face order.
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = right, down, -fwd
    view[:3, 3] = -view[:3, :3] @ eye
    proj = np.zeros((4, 4))
    proj[0, 0] = proj[1, 1] = 1.0 / tan
    proj[2, 2] = -(far + near) / (far - near)
    proj[2, 3] = -2.0 * far * near / (far - near)
    proj[3, 2] = -1.0
    return proj @ view


def column_major(m: np.ndarray) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()


def texel_bytes(srgb: bool, samples: int, depth: bool) -> int:
    """Bytes per texel of a render target: SRGB8_ALPHA8 or RGBA32F colour, 24/8 depth."""
    return ((4 if srgb else 16) + (4 if depth else 0)) * max(samples, 1)


def face_groups(m: int, texel: int, max_dim: int) -> list[tuple[int, ...]]:
    """Faces drawn together into one column atlas: all six when the atlas stays within the
    size and byte limits, else groups of three, two or one. Big multisampled float targets
    (samples 8 at 2048 is 4x MSAA on 2x2 supersampling on llvmpipe) would pass the driver's
    per-resource limit (2 GiB on llvmpipe) in one atlas, and hold that memory afterwards."""
    for g in (6, 3, 2):
        if g * m <= max_dim and g * m * m * texel <= MAX_TARGET_BYTES:
            return [tuple(range(i, i + g)) for i in range(0, 6, g)]
    return [(face,) for face in range(6)]
