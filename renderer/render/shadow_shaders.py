"""GLSL of the shadow lookups (uniforms laid out by shadows.plan).

Each lookup offsets the receiver in world units of one shadow texel there (SIDE_BIAS,
NORMAL_BIAS, VIEW_BIAS below), then takes one bilinear depth-compare tap (hardware
2x2-texel PCF), clamped inside the light's tile. Casters are drawn dilated (DILATE_GS).
One tap, not four half a texel apart (a 3x3 footprint): llvmpipe runs every lookup for
every fragment whatever the branch around it, and the four taps were about 0.4x of the
unshadowed probe in the bench scene, one tap about 0.25x (issue 10's cost goal).
"""

from __future__ import annotations

# Where the receiver is looked up (docs/lighting.md, "Shadow bias", has the measurements):
# - SIDE_BIAS texels across the light, along the normal's part across it: at the same depth
#   the receiver's own surface there lies tan(angle) per texel further from the light, so
#   any offset over the filter's reach (a texel, sqrt(2) diagonally) clears it at every
#   angle; and it moves nothing towards the light, where a wall it meets would be crossed;
# - NORMAL_BIAS texels along the normal, for depth precision where the light hits head on;
# - VIEW_BIAS texels towards the probe, at most VIEW_REACH of the way there: the probe sees
#   the receiver, so that way is open space, away from the walls a joint or a corner makes
#   with it (a zero-thickness wall meets its neighbour at equal depth: no depth offset
#   alone can tell the two apart within a texel of the joint).
SIDE_BIAS = 2.0  # texels
NORMAL_BIAS = 0.2  # texels
VIEW_BIAS = 3.0  # texels
VIEW_REACH = 0.5  # of the distance to the probe

_COMMON = """
uniform sampler2DShadow u_shadow_atlas;
uniform vec2 u_shadow_texel;  // 1 / atlas size
float shadow_pcf(vec3 c, vec4 rect) {{
    // Half a texel in from the tile's edge the 2x2 footprint stays on the tile.
    vec2 h = 0.5 * u_shadow_texel;
    return texture(u_shadow_atlas, vec3(clamp(c.xy, rect.xy + h, rect.zw - h), c.z));
}}
// The receiver moved off its surface by `texel` world units per shadow texel (u_eye: the
// probe's position, declared by every lit shader).
vec3 shadow_offset(vec3 p, vec3 n, vec3 L, float texel) {{
    vec3 Nl = normalize(n);
    Nl = dot(Nl, L) < 0.0 ? -Nl : Nl;
    vec3 side = Nl - dot(Nl, L) * L;  // across the light, length sin(angle)
    vec3 e = u_eye - p;
    float de = length(e);
    vec3 view = e * (min({view:.4f} * texel, {reach:.4f} * de) / max(de, 1e-6));
    return p + texel * ({side:.4f} * side / max(length(side), 0.1) + {normal:.4f} * Nl) + view;
}}
float shadow_proj(mat4 m, vec4 rect, vec3 p) {{
    vec4 q = m * vec4(p, 1.0);
    if (q.w <= 0.0) return 1.0;
    vec3 c = q.xyz / q.w;
    if (any(lessThan(c.xy, rect.xy)) || any(greaterThan(c.xy, rect.zw)) || c.z > 1.0)
        return 1.0;  // outside the tile: nothing there casts
    return shadow_pcf(c, rect);
}}
"""

_DIRECTIONAL = """
uniform mat4 u_dir_smat[{n}];   // world -> (atlas uv, depth)
uniform vec4 u_dir_srect[{n}];  // tile in atlas uv; z <= 0: no shadow
uniform vec2 u_dir_sbias[{n}];  // world size of a texel
float shadow_dir(int i, vec3 L, vec3 p, vec3 n) {{
    vec4 rect = u_dir_srect[i];
    if (rect.z <= 0.0) return 1.0;
    // Orthographic: w is 1, depth spans every receiver, and a receiver outside the casters'
    // fit is clamped onto the tile's empty margin (shadows.FIT_MARGIN): no bounds test.
    vec3 c = (u_dir_smat[i] * vec4(shadow_offset(p, n, L, u_dir_sbias[i].x), 1.0)).xyz;
    return shadow_pcf(c, rect);
}}
"""

_SPOT = """
uniform mat4 u_spot_smat[{n}];
uniform vec4 u_spot_srect[{n}];
uniform vec2 u_spot_sbias[{n}];  // y: texel size per unit of distance
float shadow_spot(int i, vec3 L, vec3 p, vec3 n, float d2) {{
    if (u_spot_srect[i].z <= 0.0) return 1.0;
    vec3 q = shadow_offset(p, n, L, u_spot_sbias[i].y * sqrt(d2));
    return shadow_proj(u_spot_smat[i], u_spot_srect[i], q);
}}
"""

# Faces as in conventions.FACE_BASIS: (sc, tc) = (d.right, d.down) / d.fwd.
_POINT = """
uniform vec4 u_point_sinfo[{n}];  // first tile (u, v), tile (w, h) in atlas uv; z <= 0: none
uniform vec4 u_point_sz[{n}];     // depth = x - y / distance along the face axis; z: tan; w
float shadow_point(int i, vec3 L, vec3 p, vec3 n, float d2) {{
    vec4 info = u_point_sinfo[i];
    if (info.z <= 0.0) return 1.0;
    vec4 z = u_point_sz[i];
    vec3 d = shadow_offset(p, n, L, z.w * sqrt(d2)) - (p + L * sqrt(d2));
    vec3 a = abs(d);
    float face;
    float ma;
    vec2 st;
    if (a.x >= a.y && a.x >= a.z) {{
        face = d.x > 0.0 ? 0.0 : 1.0;
        ma = a.x;
        st = d.x > 0.0 ? vec2(-d.z, -d.y) : vec2(d.z, -d.y);
    }} else if (a.y >= a.z) {{
        face = d.y > 0.0 ? 2.0 : 3.0;
        ma = a.y;
        st = d.y > 0.0 ? vec2(d.x, d.z) : vec2(d.x, -d.z);
    }} else {{
        face = d.z > 0.0 ? 4.0 : 5.0;
        ma = a.z;
        st = d.z > 0.0 ? vec2(d.x, -d.y) : vec2(-d.x, -d.y);
    }}
    vec2 f = 0.5 + 0.5 * st / (ma * z.z);
    float x0 = info.x + face * info.z;
    vec4 rect = vec4(x0, info.y, x0 + info.z, info.y + info.w);
    vec3 c = vec3(rect.xy + f * info.zw, z.x - z.y / max(ma, 1e-6));
    return shadow_pcf(c, rect);
}}
"""


def shadow_glsl(n_directional: int, n_point: int, n_spot: int) -> str:
    parts = [_COMMON.format(side=SIDE_BIAS, normal=NORMAL_BIAS, view=VIEW_BIAS, reach=VIEW_REACH)]
    if n_directional:
        parts.append(_DIRECTIONAL.format(n=n_directional))
    if n_point:
        parts.append(_POINT.format(n=n_point))
    if n_spot:
        parts.append(_SPOT.format(n=n_spot))
    return "".join(parts)


# Depth of glTF MASK (and BLEND, see shadow_gltf) materials: a texel whose alpha (factor x
# vertex colour x base colour texture, as the material shader computes it) is under the
# cutoff casts nothing. Vertex layout as gltf_shaders.VERTEX_FORMAT.
CUTOUT_VS = """
#version 330
uniform mat4 u_viewproj;
in vec3 in_pos;
in vec2 in_uv0;
in vec2 in_uv1;
in float in_alpha;
out vec2 v_uv0;
out vec2 v_uv1;
out float v_alpha;
void main() {
    v_uv0 = in_uv0;
    v_uv1 = in_uv1;
    v_alpha = in_alpha;
    gl_Position = u_viewproj * vec4(in_pos, 1.0);
}
"""

CUTOUT_FS = """
#version 330
uniform float u_alpha;         // base colour factor's alpha
uniform float u_alpha_cutoff;
uniform bool u_textured;
uniform bool u_uv1;            // the base colour texture's TEXCOORD_1
uniform sampler2D u_base_tex;
uniform mat3 u_base_xf;        // KHR_texture_transform on (u, v, 1)
in vec2 v_uv0;
in vec2 v_uv1;
in float v_alpha;
void main() {
    float a = u_alpha * v_alpha;
    if (u_textured)
        a *= texture(u_base_tex, (u_base_xf * vec3(u_uv1 ? v_uv1 : v_uv0, 1.0)).xy).a;
    if (a < u_alpha_cutoff) discard;
}
"""


# Casters are drawn dilated by DILATE texels (conservative rasterisation in a geometry
# shader): each triangle's edges move out, the new corners' depth is on the triangle's own
# plane. A zero-thickness wall's edge then covers the texels a lookup's filter reaches past
# it: without it they are empty (read lit), the sliver along the joint of two walls.
# Shadows grow by about as much; a receiver's own plane is unchanged (it is extended along
# itself), and so is a cut-out (MASK and BLEND casters are not dilated).
DILATE = 2.0  # texels
DILATE_GS = """
#version 330
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
uniform vec2 u_dilate;  // clip-space x, y of one texel of the tile
uniform float u_texels;  // DILATE
void main() {
    vec4 c[3] = vec4[3](gl_in[0].gl_Position, gl_in[1].gl_Position, gl_in[2].gl_Position);
    vec3 p[3];
    float area = 0.0;
    bool keep = min(c[0].w, min(c[1].w, c[2].w)) <= 1e-9;  // crosses a perspective eye
    if (!keep) {
        for (int i = 0; i < 3; ++i)  // texels across, NDC depth (linear across the tile)
            p[i] = vec3(c[i].xy / (c[i].w * u_dilate), c[i].z / c[i].w);
        vec2 a = p[1].xy - p[0].xy, b = p[2].xy - p[0].xy;
        area = a.x * b.y - a.y * b.x;
        keep = abs(area) < 1e-4;  // edge-on: no plane to extend along, none to cover
    }
    if (keep) {
        for (int i = 0; i < 3; ++i) {
            gl_Position = c[i];
            EmitVertex();
        }
        EndPrimitive();
        return;
    }
    vec2 a = p[1].xy - p[0].xy, b = p[2].xy - p[0].xy;
    float za = p[1].z - p[0].z, zb = p[2].z - p[0].z;
    vec2 slope = vec2(za * b.y - zb * a.y, a.x * zb - b.x * za) / area;  // d depth / d texel
    float s = sign(area);
    for (int i = 0; i < 3; ++i) {
        vec2 e0 = p[i].xy - p[(i + 2) % 3].xy, e1 = p[(i + 1) % 3].xy - p[i].xy;
        vec2 n0 = s * normalize(vec2(e0.y, -e0.x)), n1 = s * normalize(vec2(e1.y, -e1.x));
        // The corner of the two moved edges; a sharp corner's is clamped (4 texels out).
        vec2 off = u_texels * (n0 + n1) / max(1.0 + dot(n0, n1), 0.5);
        float z = clamp(p[i].z + dot(slope, off), -1.0, 1.0);
        gl_Position = vec4((p[i].xy + off) * u_dilate, z, 1.0);
        EmitVertex();
    }
    EndPrimitive();
}
"""
