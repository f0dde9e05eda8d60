"""GLSL sources.

Shading: Lambert diffuse plus a GGX specular lobe (the glTF metallic-roughness BRDF, the
spec's complete model: height-correlated Smith visibility, Schlick Fresnel on VdotH),
punctual lights (each shadowed by its shadow map, see shadows.py), a constant ambient term
times the base colour, and emissive on top. Surfaces are two-sided.

Programs are specialised per light count and sky kind: on llvmpipe every uniform branch
and dynamic loop costs per fragment, so generated straight-line code is much faster.
Targets are linear float or SRGB8_ALPHA8 with GL_FRAMEBUFFER_SRGB enabled, so the driver
does the sRGB encoding (cheaper than pow() per fragment).
"""

from __future__ import annotations

from ..skylight.glsl import ENV_GLSL
from .shadow_shaders import shadow_glsl

MAX_LIGHTS = 64

SCENE_VS = """
#version 330
uniform mat4 u_viewproj;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
in vec3 in_emissive;
in vec2 in_rm;
out vec3 v_pos;
out vec3 v_normal;
flat out vec3 v_color;
flat out vec3 v_emissive;
flat out vec2 v_rm;
void main() {
    v_pos = in_pos;
    v_normal = in_normal;
    v_color = in_color;
    v_emissive = in_emissive;
    v_rm = in_rm;
    gl_Position = u_viewproj * vec4(in_pos, 1.0);
}
"""

# gv: the view half of the height-correlated Smith term, the same for every light.
# D * Vis is one division; pow(x, 5) is multiplications (llvmpipe expands pow to exp2/log2).
# The glTF spec's complete model, mix(dielectric, metal, metallic) (Appendix B): the
# specular part is (s0 + s1 * (1 - v.h)^5) * D * Vis, the two lobes' Schlick Fresnel mixed
# (see lobes), the diffuse (1 - m) * base / pi under the dielectric layer's own Fresnel
# F(0.04), not 1 - F(mix(0.04, base, m)).
# Declared ahead of the environment and BRDF code of both scene programs.
DIELECTRIC_GLSL = """
// The dielectric layer's F0 and weight (its F90): ((ior - 1) / (ior + 1))^2 times the
// specular colour, and the specular factor (KHR_materials_ior, _specular); the glTF
// program sets them per fragment, the request program keeps the core 0.04 and 1.
vec3 d_f0 = vec3(0.04);
float d_w = 1.0;
"""

BRDF_GLSL = """
vec3 brdf(vec3 N, vec3 V, vec3 L, float NdotV, float gv, float a2, vec3 s0, vec3 s1,
          vec3 diffuse) {
    float NdotL = max(dot(N, L), 0.0);
    vec3 H = normalize(L + V);
    float NdotH = max(dot(N, H), 0.0);
    float VdotH = max(dot(V, H), 0.0);
    float dd = NdotH * NdotH * (a2 - 1.0) + 1.0;
    float gl = NdotV * sqrt(NdotL * NdotL * (1.0 - a2) + a2);
    float d_vis = (0.5 / PI) * a2 / max(dd * dd * (NdotL * gv + gl), 1e-12);
    float x = 1.0 - VdotH;
    float x2 = x * x;
    float x5 = x2 * x2 * x;
    vec3 F = s0 + s1 * x5;
    vec3 fd = d_f0 + (1.0 - d_f0) * x5;
    float Fd = d_w * max(max(fd.r, fd.g), fd.b);  // fresnel_mix: weight * max_value(fr)
    vec3 f = ((1.0 - Fd) * diffuse + F * d_vis) * NdotL;
#ifdef LAYERS
    f = layered(f, N, V, L);  // clearcoat and sheen over the base (layer_shaders.py)
#endif
    return f;
}
// Multiple-scattering energy compensation (Turquin 2019, as Filament and three.js): each
// lobe times 1 + F0 (1 / Ess - 1), Ess = A + B its single-scattering albedo at n.v (the DFG
// table). With it, F = s0 + s1 * (1 - v.h)^5 is mix(dielectric, metal, metallic)'s Fresnel,
// each lobe compensated with its own F0 (d_f0, base); cd is the dielectric's factor.
void lobes(vec3 base, float metal, float NdotV, float roughness,
           out vec3 s0, out vec3 s1, out vec3 cd) {
    vec2 ab = texture(u_dfg, vec2(NdotV, roughness)).rg;
    float k = 1.0 / max(ab.x + ab.y, 1e-3) - 1.0;
    cd = 1.0 + d_f0 * k;
    vec3 cm = 1.0 + base * k;
    s0 = (1.0 - metal) * d_w * cd * d_f0 + metal * cm * base;
    s1 = (1.0 - metal) * d_w * cd * (1.0 - d_f0) + metal * cm * (1.0 - base);
}
"""

_SCENE_FS_HEAD = """
#version 330
const float PI = 3.14159265358979;
uniform float u_exposure;
uniform vec3 u_eye;
uniform vec3 u_ambient;
uniform sampler2D u_dfg;   // the split-sum table, x: NdotV, y: roughness
{dielectric}
{uniforms}
{env_glsl}
in vec3 v_pos;
in vec3 v_normal;
flat in vec3 v_color;
flat in vec3 v_emissive;
flat in vec2 v_rm;
out vec4 f_color;
{brdf}
void main() {{
    vec3 V = normalize(u_eye - v_pos);
    vec3 N = normalize(v_normal);
    N = dot(N, V) < 0.0 ? -N : N;
    float metal = v_rm.y;
    float a = max(v_rm.x * v_rm.x, 1e-3);
    float a2 = a * a;
    vec3 diffuse = v_color * (1.0 - metal) / PI;
    float NdotV = max(dot(N, V), 1e-4);
    float gv = sqrt(NdotV * NdotV * (1.0 - a2) + a2);
    vec3 s0, s1, cd;
    lobes(v_color, metal, NdotV, v_rm.x, s0, s1, cd);
    vec3 lo = u_ambient * v_color;
{env}
{body}
    f_color = vec4(u_exposure * (lo + v_emissive), 1.0);
}}
"""

# The light loops read N, V, NdotV, gv, a2, s0, s1, diffuse and v_pos, and add to lo.
_DIRECTIONAL = """
    for (int i = 0; i < {n}; ++i)  // u_dir_to_light: unit vector towards the light
        lo += brdf(N, V, u_dir_to_light[i], NdotV, gv, a2, s0, s1, diffuse)
            * u_dir_radiance[i]{dir_vis};
"""

_POINT = """
    for (int i = 0; i < {n}; ++i) {{
        vec3 toL = u_point_pos[i].xyz - v_pos;
        float d2 = max(dot(toL, toL), 1e-8);
        float r = d2 * u_point_pos[i].w;  // w = 1 / range^2, 0 for no range
        float w = clamp(1.0 - r * r, 0.0, 1.0);
        vec3 E = u_point_radiance[i] * (w * w / d2);
        lo += brdf(N, V, toL * inversesqrt(d2), NdotV, gv, a2, s0, s1, diffuse) * E{point_vis};
    }}
"""

# KHR_lights_punctual's cone: t = saturate(cos(angle) * scale + offset), squared, with
# scale = 1 / max(cos(inner) - cos(outer), 0.001) and offset = -cos(outer) * scale.
_SPOT = """
    for (int i = 0; i < {n}; ++i) {{
        vec3 toL = u_spot_pos[i].xyz - v_pos;
        float d2 = max(dot(toL, toL), 1e-8);
        float r = d2 * u_spot_pos[i].w;
        float w = clamp(1.0 - r * r, 0.0, 1.0);
        vec3 L = toL * inversesqrt(d2);
        float t = clamp(-dot(u_spot_dir[i].xyz, L) * u_spot_dir[i].w + u_spot_cone[i], 0.0, 1.0);
        vec3 E = u_spot_radiance[i] * (w * w * t * t / d2);
        lo += brdf(N, V, L, NdotV, gv, a2, s0, s1, diffuse) * E{spot_vis};
    }}
"""


def light_code(
    n_directional: int, n_point: int, n_spot: int = 0, shadows: bool = False
) -> tuple[str, str]:
    """(uniform declarations and functions, body) of the light loops for these counts;
    with `shadows`, each light's term is times its visibility in the shadow atlas."""
    uniforms, body = [], []
    vis = {"dir_vis": "", "point_vis": "", "spot_vis": ""}
    if shadows:
        vis = {
            # Surfaces turned away from a light need no lookup (their term is 0 anyway).
            "dir_vis": " * (dot(N, u_dir_to_light[i]) > 0.0"
            " ? shadow_dir(i, u_dir_to_light[i], v_pos, v_normal) : 0.0)",
            "point_vis": " * (dot(N, toL) > 0.0"
            " ? shadow_point(i, toL * inversesqrt(d2), v_pos, v_normal, d2) : 0.0)",
            "spot_vis": " * (dot(N, L) > 0.0 ? shadow_spot(i, L, v_pos, v_normal, d2) : 0.0)",
        }
    if n_directional:
        uniforms += [
            f"uniform vec3 u_dir_to_light[{n_directional}];",
            f"uniform vec3 u_dir_radiance[{n_directional}];",
        ]
        body.append(_DIRECTIONAL.format(n=n_directional, **vis))
    if n_point:
        uniforms += [
            f"uniform vec4 u_point_pos[{n_point}];",
            f"uniform vec3 u_point_radiance[{n_point}];",
        ]
        body.append(_POINT.format(n=n_point, **vis))
    if n_spot:
        uniforms += [
            f"uniform vec4 u_spot_pos[{n_spot}];",  # w = 1 / range^2
            f"uniform vec4 u_spot_dir[{n_spot}];",  # travel direction, w = cone scale
            f"uniform float u_spot_cone[{n_spot}];",  # cone offset
            f"uniform vec3 u_spot_radiance[{n_spot}];",
        ]
        body.append(_SPOT.format(n=n_spot, **vis))
    if shadows:
        uniforms.append(shadow_glsl(n_directional, n_point, n_spot))
    return "\n".join(uniforms), "".join(body)


# The environment term (renderer/skylight), where the scene has one.
ENV_TERM = "    lo += env_light(v_pos, N, V, NdotV, {roughness}, s0, s1, cd, diffuse);"


def scene_fs(
    n_directional: int, n_point: int, n_spot: int = 0, shadows: bool = False, env: bool = False
) -> str:
    uniforms, body = light_code(n_directional, n_point, n_spot, shadows)
    return _SCENE_FS_HEAD.format(
        dielectric=DIELECTRIC_GLSL,
        uniforms=uniforms,
        body=body,
        brdf=BRDF_GLSL,
        env_glsl=ENV_GLSL if env else "",
        env=ENV_TERM.format(roughness="v_rm.x") if env else "",
    )


# Full-screen triangle at the far plane, drawn after the geometry with depth test LEQUAL.
# The unnormalised view direction is affine in screen space, so it is interpolated exactly.
FULLSCREEN_VS = """
#version 330
uniform float u_tan;
uniform vec3 u_fwd;
uniform vec3 u_right;
uniform vec3 u_down;
out vec3 v_dir;
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
    v_dir = u_fwd + u_tan * (p.x * u_right + p.y * u_down);
    gl_Position = vec4(p, 1.0, 1.0);
}
"""

_SKY_FS = """
#version 330
uniform float u_exposure;
uniform vec3 u_zenith;
uniform vec3 u_horizon;
uniform vec3 u_ground;
uniform vec2 u_origin;   // viewport origin inside the atlas
uniform float u_size;    // viewport edge in pixels
uniform float u_snap;    // sub-pixels per texel when supersampling stands in for MSAA
uniform float u_tan;
uniform vec3 u_fwd;
uniform vec3 u_right;
uniform vec3 u_down;
{env}
in vec3 v_dir;
out vec4 f_color;
vec3 view_dir() {{
{direction}
}}
void main() {{
    vec3 d = view_dir();
{colour}
    f_color = vec4(u_exposure * c, 1.0);
}}
"""

_DIR_INTERPOLATED = "    return normalize(v_dir);"
# Anti-aliasing by supersampling shades the sky once per texel, as MSAA does.
_DIR_SNAPPED = """    vec2 pix = (floor((gl_FragCoord.xy - u_origin) / u_snap) + 0.5) * u_snap;
    vec2 ndc = pix / u_size * 2.0 - 1.0;
    return normalize(u_fwd + u_tan * (ndc.x * u_right + ndc.y * u_down));"""
# The view direction in the image's frame: rotated back by the rotation about +Y.
_ROTATE = "    vec3 e = vec3(u_rot.x * d.x - u_rot.y * d.z, d.y, u_rot.y * d.x + u_rot.x * d.z);\n"
_SKY_COLOUR = {
    "gradient": "    vec3 c = mix(u_horizon, d.y >= 0.0 ? u_zenith : u_ground, abs(d.y));",
    "direction": "    vec3 c = 0.5 * d + 0.5;",
    # Hosek-Wilkie 2012 (parameters: renderer/sky/hosek.py), 0 below the horizon.
    "sky": """    vec3 c = vec3(0.0);
    if (d.y >= 0.0) {
        float cg = clamp(dot(d, u_sun), -1.0, 1.0);
        float g = acos(cg);
        vec3 chi = (1.0 + cg * cg) / pow(1.0 + u_hw[8] * u_hw[8] - 2.0 * u_hw[8] * cg, vec3(1.5));
        c = (1.0 + u_hw[0] * exp(u_hw[1] / (d.y + 0.01)))
            * (u_hw[2] + u_hw[3] * exp(u_hw[4] * g) + u_hw[5] * (cg * cg) + u_hw[6] * chi
               + u_hw[7] * sqrt(d.y)) * u_hw_rad;
        if (cg >= u_sun_cos) c += u_sun_radiance;
    }""",
    # Equirect: the README's mapping of our own equirect output, at level 0 (the
    # longitude wrap would fool implicit derivatives). Beyond the centre of the first and
    # last rows the value goes linearly in latitude to the pole's, the row's mean.
    "equirect": _ROTATE
    + """    float u = atan(e.x, -e.z) * (0.5 / PI) + 0.5;
    float v = acos(clamp(e.y, -1.0, 1.0)) / PI;
    float edge = 0.5 / u_env_rows;
    vec3 c = textureLod(u_env, vec2(u, clamp(v, edge, 1.0 - edge)), 0.0).rgb;
    if (v < edge) c = mix(u_pole_top, c, v / edge);
    else if (v > 1.0 - edge) c = mix(u_pole_bottom, c, (1.0 - v) / edge);
    c *= u_intensity;""",
    # Cube: the seam correction of the README's cubeprobe_lookup, k = (N-1)/N for 'fov'.
    "cube": _ROTATE
    + """    vec3 a = abs(e);
    if (a.x >= a.y && a.x >= a.z) e.yz *= u_env_k;
    else if (a.y >= a.z) e.xz *= u_env_k;
    else e.xy *= u_env_k;
    vec3 c = u_intensity * textureLod(u_env, e, 0.0).rgb;""",
}
_ENV_UNIFORMS = {
    "equirect": """const float PI = 3.14159265358979;
uniform sampler2D u_env;
uniform float u_env_rows;
uniform vec3 u_pole_top;
uniform vec3 u_pole_bottom;""",
    "cube": "uniform samplerCube u_env;",
}
_HOSEK_UNIFORMS = """uniform vec3 u_hw[9];  // A..G, I, H per channel, as the dataset orders them
uniform vec3 u_hw_rad;
uniform vec3 u_sun;
uniform float u_sun_cos;
uniform vec3 u_sun_radiance;"""
_ENV_COMMON = """
uniform vec2 u_rot;  // cos, sin of the rotation
uniform float u_intensity;
uniform float u_env_k;"""


def sky_fs(kind: str, snapped: bool) -> str:
    """Sky for `kind` 'gradient', 'direction', 'sky', 'equirect' or 'cube' (an image
    background; a constant sky is the clear colour)."""
    env = _ENV_UNIFORMS[kind] + _ENV_COMMON if kind in _ENV_UNIFORMS else ""
    env = _HOSEK_UNIFORMS if kind == "sky" else env
    return _SKY_FS.format(
        direction=_DIR_SNAPPED if snapped else _DIR_INTERPOLATED,
        colour=_SKY_COLOUR[kind],
        env=env,
    )


POST_VS = """
#version 330
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
    gl_Position = vec4(p, 0.0, 1.0);
}
"""

# Box-filters a k x k block of a linear atlas (k = 1: copy).
POST_FS = """
#version 330
uniform sampler2D u_src;
uniform int u_k;
out vec4 f_color;
void main() {
    ivec2 base = ivec2(gl_FragCoord.xy) * u_k;
    vec3 acc = vec3(0.0);
    for (int y = 0; y < u_k; ++y)
        for (int x = 0; x < u_k; ++x)
            acc += texelFetch(u_src, base + ivec2(x, y), 0).rgb;
    f_color = vec4(acc / float(u_k * u_k), 1.0);
}
"""

# Floors for the benchmark: constant colour, positions only.
FLAT_VS = """
#version 330
uniform mat4 u_viewproj;
in vec3 in_pos;
void main() { gl_Position = u_viewproj * vec4(in_pos, 1.0); }
"""

FLAT_FS = """
#version 330
out vec4 f_color;
void main() { f_color = vec4(0.8, 0.8, 0.8, 1.0); }
"""

# The sky mask of bounce 0 (renderer/skylight): every surface black in front of the sky,
# its alpha 2 + the distance to the eye (the sky's is 1), for the irradiance volume.
BLACK_FS = """
#version 330
uniform vec3 u_eye;
in vec3 v_pos;
out vec4 f_color;
void main() { f_color = vec4(0.0, 0.0, 0.0, 2.0 + distance(v_pos, u_eye)); }
"""

# Shadow maps: depth only.
DEPTH_FS = """
#version 330
void main() {}
"""
