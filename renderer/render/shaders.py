"""GLSL sources. Shading: Lambert diffuse plus a GGX specular lobe (glTF metallic-roughness
BRDF, height-correlated Smith visibility, Schlick Fresnel), unshadowed punctual lights,
a constant ambient term times the base colour, and emissive on top."""

MAX_LIGHTS = 64

# Targets are linear float or SRGB8_ALPHA8 with GL_FRAMEBUFFER_SRGB enabled, so the
# driver does the sRGB encoding (much cheaper than pow() per fragment on llvmpipe).
_COMMON = """
#version 330
uniform float u_exposure;
vec4 finish(vec3 radiance) {
    return vec4(u_exposure * radiance, 1.0);
}
"""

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

SCENE_FS = (
    _COMMON
    + f"""
const float PI = 3.14159265358979;
uniform vec3 u_eye;
uniform vec3 u_ambient;
uniform int u_light_count;
uniform vec4 u_light_pos[{MAX_LIGHTS}];    // w = 0: xyz is the direction towards the light
uniform vec4 u_light_color[{MAX_LIGHTS}];  // rgb = colour * intensity, w = range (0: none)
in vec3 v_pos;
in vec3 v_normal;
flat in vec3 v_color;
flat in vec3 v_emissive;
flat in vec2 v_rm;
out vec4 f_color;
void main() {{
    vec3 V = normalize(u_eye - v_pos);
    vec3 N = normalize(v_normal);
    if (dot(N, V) < 0.0) N = -N;  // surfaces are two-sided
    float metal = v_rm.y;
    float a = max(v_rm.x * v_rm.x, 1e-3);
    float a2 = a * a;
    vec3 f0 = mix(vec3(0.04), v_color, metal);
    vec3 diffuse = v_color * (1.0 - metal) / PI;
    float NdotV = max(dot(N, V), 1e-4);
    vec3 lo = u_ambient * v_color;
    for (int i = 0; i < u_light_count; ++i) {{
        vec4 lp = u_light_pos[i];
        vec3 L = lp.xyz;
        vec3 E = u_light_color[i].rgb;
        if (lp.w > 0.5) {{
            vec3 toL = lp.xyz - v_pos;
            float d2 = max(dot(toL, toL), 1e-8);
            L = toL * inversesqrt(d2);
            E /= d2;
            float range = u_light_color[i].w;
            if (range > 0.0) {{
                float r = d2 / (range * range);
                float w = clamp(1.0 - r * r, 0.0, 1.0);
                E *= w * w;
            }}
        }}
        float NdotL = dot(N, L);
        if (NdotL <= 0.0) continue;
        vec3 H = normalize(L + V);
        float NdotH = max(dot(N, H), 0.0);
        float VdotH = max(dot(V, H), 0.0);
        float dd = NdotH * NdotH * (a2 - 1.0) + 1.0;
        float D = a2 / (PI * dd * dd);
        float vis = 0.5 / (NdotL * sqrt(NdotV * NdotV * (1.0 - a2) + a2)
                         + NdotV * sqrt(NdotL * NdotL * (1.0 - a2) + a2));
        vec3 F = f0 + (1.0 - f0) * pow(1.0 - VdotH, 5.0);
        lo += ((1.0 - F) * diffuse + F * (D * vis)) * E * NdotL;
    }}
    f_color = finish(lo + v_emissive);
}}
"""
)

# Full-screen triangle at the far plane, drawn after the geometry with depth test LEQUAL.
FULLSCREEN_VS = """
#version 330
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
    gl_Position = vec4(p, 1.0, 1.0);
}
"""

BACKGROUND_FS = (
    _COMMON
    + """
uniform vec2 u_origin;   // viewport origin inside the atlas
uniform float u_size;    // viewport edge in pixels
uniform float u_tan;     // tan(fov / 2)
uniform float u_snap;    // > 1: evaluate at the centre of each u_snap x u_snap block
uniform vec3 u_fwd;
uniform vec3 u_right;
uniform vec3 u_down;
uniform int u_kind;      // 0 colour, 1 gradient, 2 direction
uniform vec3 u_c0;
uniform vec3 u_c1;
uniform vec3 u_c2;
out vec4 f_color;
void main() {
    vec2 pix = gl_FragCoord.xy - u_origin;
    // Anti-aliasing by supersampling shades the sky once per texel, as MSAA does.
    if (u_snap > 1.0) pix = (floor(pix / u_snap) + 0.5) * u_snap;
    vec2 ndc = pix / u_size * 2.0 - 1.0;
    vec3 d = normalize(u_fwd + u_tan * (ndc.x * u_right + ndc.y * u_down));
    vec3 c = u_c0;
    if (u_kind == 1) {
        c = d.y >= 0.0 ? mix(u_c1, u_c0, d.y) : mix(u_c1, u_c2, -d.y);
    } else if (u_kind == 2) {
        c = 0.5 * d + 0.5;
    }
    f_color = finish(c);
}
"""
)

# Box-filters a k x k block of a linear atlas (k = 1: copy).
POST_FS = (
    _COMMON
    + """
uniform sampler2D u_src;
uniform int u_k;
out vec4 f_color;
void main() {
    ivec2 base = ivec2(gl_FragCoord.xy) * u_k;
    vec3 acc = vec3(0.0);
    for (int y = 0; y < u_k; ++y)
        for (int x = 0; x < u_k; ++x)
            acc += texelFetch(u_src, base + ivec2(x, y), 0).rgb;
    f_color = finish(acc / float(u_k * u_k));
}
"""
)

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
