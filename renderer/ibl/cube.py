"""Cube addressing on the GPU: a linear radiance cube map with its mip chain, and the
atlas every filter writes into (six faces in a column, one texel per output direction).

Output texel (column i, row j) of face f looks along fwd + sc*right + tc*down with
sc, tc from the seam mode (renderer.conventions); for seam "fov" those components are
exact in float (each is +-1, sc or tc), so twin edge texels on adjacent faces get
bit-identical directions and therefore identical filtered values.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from ..conventions import FACE_BASIS, SeamMode, lookup_scale


class RadianceCube:
    """A linear RGBA16F cube map and its box-filtered mip chain, of faces rendered with seam
    "none" (90-degree faces, which GL's cube addressing samples as they are) or "fov" (the
    probe's own level 0: filters then scale a lookup's two minor components by
    `lookup_scale`, (N-1)/N, at every mip level, as a 2x2 box mip of the stretched grid keeps
    level 0's texel-centre mapping)."""

    def __init__(self, ctx: moderngl.Context, faces: np.ndarray, seam: SeamMode = "none") -> None:
        if faces.ndim != 4 or faces.shape[0] != 6 or faces.shape[1] != faces.shape[2]:
            raise ValueError(f"faces must be (6, N, N, 4), got {faces.shape}")
        self.size = int(faces.shape[1])
        if self.size & (self.size - 1):
            raise ValueError("the radiance cube needs a power-of-two size")
        self.texture = ctx.texture_cube((self.size, self.size), 4, dtype="f2")
        data = np.ascontiguousarray(faces, dtype=np.float16)
        for f in range(6):
            self.texture.write(f, data[f].tobytes())
        # 2x2 box filtering per face is the exact footprint mean for 90-degree faces.
        self.texture.build_mipmaps()
        # Each sample's lod is the same for every texel (samples.py), so picking the nearest
        # mip makes no discontinuity; it is 30% faster than trilinear on llvmpipe for the
        # same error against quadrature.
        self.texture.filter = (moderngl.LINEAR_MIPMAP_NEAREST, moderngl.LINEAR)
        self.levels = int(math.log2(self.size)) + 1
        self.lookup_scale = lookup_scale(self.size, seam)

    def release(self) -> None:
        self.texture.release()


def coord_affine(n: int, seam: SeamMode) -> tuple[float, float]:
    """(a, b) with face coordinate = a * index + b (texel centres, conventions.texel_coords).
    A 1x1 level uses its face centre in both modes (a fov 1x1 face is then averaged)."""
    if seam == "fov" and n >= 2:
        return 2.0 / (n - 1), -1.0
    return 2.0 / n, -1.0 + 1.0 / n


ATLAS_HEADER = """
#version 330
uniform vec2 u_affine;      // face coordinate = a * texel index + b
uniform int u_size;         // face edge of the output level
uniform mat3 u_basis[6];    // per face: columns fwd, right, down
// World direction (not normalised) of the output texel this fragment covers.
vec3 atlas_direction() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    int face = p.y / u_size;
    float sc = u_affine.x * float(p.x) + u_affine.y;
    float tc = u_affine.x * float(p.y - face * u_size) + u_affine.y;
    mat3 b = u_basis[face];
    return b[0] + sc * b[1] + tc * b[2];
}
"""


def basis_bytes() -> bytes:
    """u_basis as six column-major mat3: columns fwd, right, down."""
    mats = np.stack([FACE_BASIS[f] for f in range(6)])  # (6, 3 vectors, 3)
    return np.ascontiguousarray(mats, dtype="f4").tobytes()  # rows of the array = columns
