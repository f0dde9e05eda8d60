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

# Largest sample table (16 KiB of vec4, the smallest uniform block GL guarantees).
MAX_SAMPLES = 1024

# One program serves every table: the loop's cost is its texture fetches, not its bound.
_FS = (
    ATLAS_HEADER.replace("#version 330\n", f"#version 330\n#define MAX_SAMPLES {MAX_SAMPLES}\n")
    + """
uniform int u_count;
uniform samplerCube u_src;
uniform float u_src_k;        // RadianceCube.lookup_scale: 1 for 90-degree faces
// Per sample: tangent-space direction times its weight (a cube lookup ignores the length),
// and the source lod. A uniform block, not textures: on llvmpipe two texelFetch calls per
// sample cost 16 % of the filter's time (bench/ibl_bench.py, N = 256).
layout(std140) uniform Samples { vec4 u_rows[MAX_SAMPLES]; };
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
        vec4 s = u_rows[i];
        vec3 l = t * s.x + b * s.y + n * s.z;
        sum += length(s.xyz) * textureLod(u_src, src_dir(l), s.w).rgb;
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
        self.samples = ctx.buffer(reserve=MAX_SAMPLES * 16)
        cast(moderngl.UniformBlock, self.prog["Samples"]).binding = 0

    def release(self) -> None:
        self.samples.release()
        self.vao.release()
        self.prog.release()

    def level(self, src: RadianceCube, table: SampleTable, n: int, seam: SeamMode) -> np.ndarray:
        """One output level of face edge n: (6, n, n, 4) float32 linear."""
        ctx = self.ctx
        prog, vao = self.prog, self.vao
        if not 0 < table.count <= MAX_SAMPLES:
            raise ValueError(f"a sample table holds 1 to {MAX_SAMPLES} samples, not {table.count}")
        if np.any(table.weights <= 0):
            raise ValueError("sample weights must be positive (each is its direction's length)")
        rows = np.zeros((MAX_SAMPLES, 4), dtype=np.float32)
        rows[: table.count] = table.rows
        rows[: table.count, :3] *= table.weights[:, None]
        self.samples.write(rows.tobytes())
        color = ctx.texture((n, 6 * n), 4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[color])
        try:
            src.texture.use(0)
            self.samples.bind_to_uniform_block(0)
            values: dict[str, Any] = {"u_src": 0, "u_size": n, "u_count": table.count}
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
            for obj in (fbo, color):
                obj.release()
