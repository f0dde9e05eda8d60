"""The irradiance volume's ray march (volume.py) on the GPU: one full-screen pass over a
(rays x grid points) target, each fragment marching one ray from one grid point through
the probe's distance cube. It writes the flat index (face * n * n + row * n + col) of the
probe's texel where the ray first hits, -1 where it hits nothing (it sees the sky), so
the radiance of any environment taken at the same position is one numpy gather.

The same arithmetic as a numpy march, in float32: in numpy it cost 0.6 s a volume (the
Python-side direction lookups of 1.3M samples), here a few milliseconds.
"""

from __future__ import annotations

from typing import Any, cast

import moderngl
import numpy as np

_VS = """
#version 330
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
    gl_Position = vec4(p, 0.0, 1.0);
}
"""

_FS = """
#version 330
// The probe's cube, seam "none", nearest texel: r its distance (FAR where it sees the sky),
// g the texel's flat index. GL's own face selection: on llvmpipe a third of the cost of
// finding the face and texel in GLSL.
uniform samplerCube u_dist;
uniform sampler2D u_points;  // (grid points, 1): xyz
uniform sampler2D u_rays;    // (rays, 1): unit xyz
uniform vec3 u_probe;
uniform vec3 u_ext_lo;       // the scene's extent, as the probe sees it
uniform vec3 u_ext_hi;
uniform int u_steps;
uniform float u_thickness;
out float f_hit;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec3 o = texelFetch(u_points, ivec2(p.y, 0), 0).xyz;
    vec3 r = texelFetch(u_rays, ivec2(p.x, 0), 0).xyz;
    vec3 tm = max((u_ext_lo - o) / r, (u_ext_hi - o) / r);
    float t_exit = max(min(tm.x, min(tm.y, tm.z)), 1e-3) * 1.05;  // just beyond the extent
    float step_thick = 2.0 * t_exit / float(u_steps);
    f_hit = -1.0;
    for (int i = 1; i <= u_steps; ++i) {
        vec3 u = o + r * (t_exit * float(i) / float(u_steps)) - u_probe;
        float dist = length(u);
        vec2 seen = textureLod(u_dist, u, 0.0).rg;
        // on or just behind what the probe sees (volume.py: objects have a thickness)
        if (dist >= seen.r * 0.98 && dist <= seen.r + max(step_thick, u_thickness * seen.r)) {
            f_hit = seen.g;
            break;
        }
    }
}
"""

_programs: dict[int, tuple[moderngl.Program, moderngl.VertexArray]] = {}
FAR = 1e30  # the distance stored where the probe sees the sky (no hit can lie there)


def _program(ctx: moderngl.Context) -> tuple[moderngl.Program, moderngl.VertexArray]:
    key = id(ctx)  # one per context; a worker process has exactly one
    if key not in _programs:
        prog = ctx.program(vertex_shader=_VS, fragment_shader=_FS)
        _programs[key] = (prog, ctx.vertex_array(prog, []))
    return _programs[key]


def march(
    ctx: moderngl.Context,
    dist: np.ndarray,
    points: np.ndarray,
    rays: np.ndarray,
    probe: np.ndarray,
    extent: tuple[np.ndarray, np.ndarray],
    steps: int,
    thickness: float,
) -> np.ndarray:
    """(points, rays) int64: the flat texel of `dist` ((6, n, n) distances from `probe`,
    inf where it sees the sky) each ray first hits, -1 for none."""
    n = int(dist.shape[1])
    g, d = len(points), len(rays)
    prog, vao = _program(ctx)
    cube = np.empty((6, n, n, 2), dtype="f4")
    cube[..., 0] = np.where(np.isfinite(dist), dist, FAR)
    cube[..., 1] = np.arange(6 * n * n).reshape(6, n, n)
    tex_dist = ctx.texture_cube((n, n), 2, cube.tobytes(), dtype="f4")
    tex_pts = ctx.texture((g, 1), 3, np.ascontiguousarray(points, dtype="f4").tobytes(), dtype="f4")
    tex_rays = ctx.texture((d, 1), 3, np.ascontiguousarray(rays, dtype="f4").tobytes(), dtype="f4")
    color = ctx.texture((d, g), 1, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[color])
    try:
        tex_dist.filter = (moderngl.NEAREST, moderngl.NEAREST)
        tex_dist.use(0)
        for unit, tex in ((1, tex_pts), (2, tex_rays)):
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            tex.use(unit)
        values: dict[str, Any] = {"u_dist": 0, "u_points": 1, "u_rays": 2}
        values.update(u_steps=steps, u_thickness=thickness)
        values.update(u_probe=tuple(float(x) for x in probe))
        values.update(u_ext_lo=tuple(float(x) for x in extent[0]))
        values.update(u_ext_hi=tuple(float(x) for x in extent[1]))
        for name, value in values.items():
            cast(moderngl.Uniform, prog[name]).value = value
        fbo.use()
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        ctx.scissor = None
        ctx.viewport = (0, 0, d, g)
        vao.render(moderngl.TRIANGLES, vertices=3)
        out = np.empty((g, d), dtype=np.float32)
        fbo.read_into(out, viewport=(0, 0, d, g), components=1, dtype="f4")
        return np.rint(out).astype(np.int64)
    finally:
        for obj in (fbo, color, tex_rays, tex_pts, tex_dist):
            obj.release()
