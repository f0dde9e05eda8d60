"""GGX prefiltered and Lambertian irradiance cube levels by GPU importance sampling.

Each output level is one full-screen pass into a six-face column atlas: a fragment finds
its texel direction n (cube.py), builds a frame around it and sums the sample table
(samples.py) read with textureLod at each sample's own source mip (filtered importance
sampling). Values are linear float32, read back as (6, n, n, 4) with alpha 1.
"""

from __future__ import annotations

from typing import Any, cast

import moderngl
import numpy as np

from ..conventions import SeamMode
from .cube import ATLAS_HEADER, RadianceCube, basis_bytes, coord_affine
from .samples import SampleTable

# One program serves every table: the loop's cost is its texture fetches, not its bound.
_FS = (
    ATLAS_HEADER
    + """
uniform int u_count;
uniform samplerCube u_src;
uniform float u_src_k;        // RadianceCube.lookup_scale: 1 for 90-degree faces
uniform sampler2D u_rows;     // COUNT x 1: tangent-space direction, lod
uniform sampler2D u_weights;  // COUNT x 1: weight in .r
out vec4 f_color;
// A seam-"fov" source's texel centres (every mip) where GL's addressing expects 90-degree
// ones: the two minor components scaled by u_src_k (cubeprobeLookup of the README).
vec3 src_dir(vec3 d) {
    vec3 a = abs(d);
    if (a.x >= a.y && a.x >= a.z) d.yz *= u_src_k;
    else if (a.y >= a.z) d.xz *= u_src_k;
    else d.xy *= u_src_k;
    return d;
}
void main() {
    vec3 n = normalize(atlas_direction());
    // Any frame will do (the lobe is symmetric about n); this one is continuous but at the poles.
    vec3 up = abs(n.y) < 0.999 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 t = normalize(cross(up, n));
    vec3 b = cross(n, t);
    vec3 sum = vec3(0.0);
    for (int i = 0; i < u_count; ++i) {
        vec4 s = texelFetch(u_rows, ivec2(i, 0), 0);
        float w = texelFetch(u_weights, ivec2(i, 0), 0).r;
        sum += w * textureLod(u_src, src_dir(t * s.x + b * s.y + n * s.z), s.w).rgb;
    }
    f_color = vec4(sum, 1.0);
}
"""
)

_VS = """
#version 330
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
    gl_Position = vec4(p, 0.0, 1.0);
}
"""


class CubeFilter:
    """The compiled filter program; one instance per GL context."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.prog = ctx.program(vertex_shader=_VS, fragment_shader=_FS)
        self.vao = ctx.vertex_array(self.prog, [])

    def release(self) -> None:
        self.vao.release()
        self.prog.release()

    def level(self, src: RadianceCube, table: SampleTable, n: int, seam: SeamMode) -> np.ndarray:
        """One output level of face edge n: (6, n, n, 4) float32 linear."""
        ctx = self.ctx
        prog, vao = self.prog, self.vao
        rows = ctx.texture((table.count, 1), 4, table.rows.tobytes(), dtype="f4")
        weights = ctx.texture((table.count, 1), 1, table.weights.tobytes(), dtype="f4")
        color = ctx.texture((n, 6 * n), 4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[color])
        try:
            for tex in (rows, weights):
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            src.texture.use(0)
            rows.use(1)
            weights.use(2)
            values: dict[str, Any] = {"u_src": 0, "u_rows": 1, "u_weights": 2, "u_size": n}
            values.update(u_count=table.count)
            values.update(u_src_k=src.lookup_scale)
            values["u_affine"] = coord_affine(n, seam)
            for name, value in values.items():
                if name in prog:
                    cast(moderngl.Uniform, prog[name]).value = value
            cast(moderngl.Uniform, prog["u_basis"]).write(basis_bytes())
            fbo.use()
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.disable(moderngl.CULL_FACE)
            ctx.scissor = None
            ctx.viewport = (0, 0, n, 6 * n)
            vao.render(moderngl.TRIANGLES, vertices=3)
            out = np.empty((6 * n, n, 4), dtype=np.float32)
            fbo.read_into(out, viewport=(0, 0, n, 6 * n), components=4, dtype="f4")
            return out.reshape(6, n, n, 4)
        finally:
            for obj in (fbo, color, weights, rows):
                obj.release()
