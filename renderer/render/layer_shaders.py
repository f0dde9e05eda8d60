"""GLSL of the KHR_materials clearcoat and sheen layers over the base BRDF (shaders.py):
`layered(f, N, V, L)` turns the base's f * n.l for one light into the layered material's,
`layered_env` does the same for the environment term. As the specs layer them: sheen over
the base by albedo scaling, f_sheen + f_base * min(1 - max3(sheenColor) E(n.v),
1 - max3(sheenColor) E(n.l)); the clearcoat over that by fresnel_coat, mix(f, coat,
clearcoat * Fc) with Fc = F(0.04) on the coat normal's n.v and coat = D Vis n.l (GGX, alpha
= clearcoatRoughness^2, on the coat normal). The main program sets the g_ globals."""

from __future__ import annotations

from ..gltf.model import MaterialData
from .shaders import ENV_TERM

SHEEN_UNIT = 9  # texture unit of the sheen albedo table (renderer/ibl/sheen.py)

# A transmissive material's two outputs, for dual-source blending (ONE, SRC1_COLOR).
TRANSMISSION_OUTPUTS = """layout(location = 0, index = 0) out vec4 f_color;
layout(location = 0, index = 1) out vec4 f_trans;"""

LAYERS_GLSL = """
vec3 g_cc_n;         // the clearcoat's normal
float g_cc_a2;       // its alpha^2
float g_cc_w;        // clearcoat * Fc, the coat's weight over what is below
vec3 g_sheen;        // sheen colour
float g_sheen_a;     // sheen alpha
float g_sheen_r;     // sheen roughness, the table's row
float g_sheen_ev;    // max3(sheen colour) * E(n.v)
uniform sampler2D u_sheen_e;
float sheen_l(float x) {
    float t = (1.0 - g_sheen_a) * (1.0 - g_sheen_a);
    float b = mix(3.82987, 3.32435, t);
    return mix(21.5473, 25.3245, t) / (1.0 + b * pow(x, mix(0.19823, 0.16801, t)))
        + mix(-1.97760, -1.27393, t) * x + mix(-4.32054, -4.85967, t);
}
float sheen_lambda(float c) {
    return c < 0.5 ? exp(sheen_l(c)) : exp(2.0 * sheen_l(0.5) - sheen_l(1.0 - c));
}
float sheen_e(float c) {
    return texture(u_sheen_e, vec2(c, g_sheen_r)).r;
}
// KHR_materials_transmission, thin-walled: the fraction of what is behind (already drawn:
// the opaque scene and the sky) that comes straight through, blended as dst * f_trans.
// The btdf is tinted by the base colour, under the dielectric's Fresnel (split-sum at n.v),
// the sheen's scaling and the coat's weight; KHR_materials_volume adds Beer-Lambert
// absorption over the thickness, attenuationColor^(thickness / attenuationDistance).
vec3 transmittance(vec3 base, float metal, float tr, float NdotV, float roughness) {
    vec2 ab = texture(u_dfg, vec2(NdotV, roughness)).rg;
    vec3 fd = d_f0 * ab.x + ab.y;
    vec3 t = base * ((1.0 - metal) * tr * (1.0 - d_w * max(max(fd.r, fd.g), fd.b)));
#ifdef VOLUME
    float thickness = u_attenuation.a;
#ifdef THICKNESS_TEX
    thickness *= texture(u_thickness_tex, (u_thickness_xf * vec3(THICKNESS_UV, 1.0)).xy).g;
#endif
    t *= pow(u_attenuation.rgb, vec3(thickness));
#endif
#ifdef SHEEN
    t *= max(1.0 - g_sheen_ev, 0.0);
#endif
#ifdef CLEARCOAT
    t *= 1.0 - g_cc_w;
#endif
    return t;
}
vec3 layered(vec3 f, vec3 N, vec3 V, vec3 L) {
#ifdef SHEEN
    float nl = max(dot(N, L), 0.0);
    float nv = max(dot(N, V), 1e-4);
    float nh = max(dot(N, normalize(L + V)), 0.0);
    float inv = 1.0 / g_sheen_a;
    float d = (2.0 + inv) * pow(max(1.0 - nh * nh, 0.0), 0.5 * inv) / (2.0 * PI);
    float vis = 1.0 / max((1.0 + sheen_lambda(nv) + sheen_lambda(nl)) * 4.0 * nv * nl, 1e-6);
    float smax = max(max(g_sheen.r, g_sheen.g), g_sheen.b);
    float scale = min(1.0 - g_sheen_ev, 1.0 - smax * sheen_e(nl));
    f = f * max(scale, 0.0) + g_sheen * (d * vis * nl);
#endif
#ifdef CLEARCOAT
    float cl = max(dot(g_cc_n, L), 0.0);
    float cv = max(dot(g_cc_n, V), 1e-4);
    float ch = max(dot(g_cc_n, normalize(L + V)), 0.0);
    float dd = ch * ch * (g_cc_a2 - 1.0) + 1.0;
    float gv = cl * sqrt(cv * cv * (1.0 - g_cc_a2) + g_cc_a2);
    float gl = cv * sqrt(cl * cl * (1.0 - g_cc_a2) + g_cc_a2);
    float coat = (0.5 / PI) * g_cc_a2 / max(dd * dd * (gv + gl), 1e-12) * cl;
    f = mix(f, vec3(coat), g_cc_w);
#endif
    return f;
}
"""

# The environment: the sheen's scaling at n.v only (the spec's simplified form) and its own
# light the irradiance times E(n.v) sheenColor; the coat reflects the prefiltered cube at
# its roughness, times its single-scattering albedo A + B.
LAYERS_ENV_GLSL = """
vec3 layered_env(vec3 f, vec3 N, vec3 V) {
#ifdef SHEEN
    vec3 E = u_env_sh[0] + u_env_sh[1] * N.y + u_env_sh[2] * N.z + u_env_sh[3] * N.x
        + u_env_sh[4] * (N.x * N.y) + u_env_sh[5] * (N.y * N.z)
        + u_env_sh[6] * (3.0 * N.z * N.z - 1.0) + u_env_sh[7] * (N.x * N.z)
        + u_env_sh[8] * (N.x * N.x - N.y * N.y);
    float e = sheen_e(max(dot(N, V), 1e-4));
    f = f * max(1.0 - g_sheen_ev, 0.0) + u_sky_light * g_sheen * e * max(E, vec3(0.0)) / PI;
#endif
#ifdef CLEARCOAT
    float cv = max(dot(g_cc_n, V), 1e-4);
    float r = sqrt(sqrt(g_cc_a2));
    vec2 ab = texture(u_dfg, vec2(cv, r)).rg;
    vec3 pre = textureLod(u_env, reflect(-V, g_cc_n), r * u_env_lod).rgb;
    f = mix(f, u_sky_light * (ab.x + ab.y) * pre, g_cc_w);
#endif
    return f;
}
"""

# The layers' inputs, per fragment; N and V are the base's (normal-mapped, flipped).
LAYER_SETUP = """
#ifdef CLEARCOAT
    vec2 cc = u_clearcoat;
#ifdef CLEARCOAT_TEX
    cc.x *= texture(u_clearcoat_tex, (u_clearcoat_xf * vec3(CLEARCOAT_UV, 1.0)).xy).r;
#endif
#ifdef CLEARCOAT_ROUGHNESS_TEX
    cc.y *= texture(u_clearcoat_roughness_tex,
                    (u_clearcoat_roughness_xf * vec3(CLEARCOAT_ROUGHNESS_UV, 1.0)).xy).g;
#endif
    g_cc_n = normalize(v_normal);  // without its own normal map the coat has the geometry's
#ifdef CLEARCOAT_NORMAL_TEX
    vec3 ct = v_tangent.xyz - g_cc_n * dot(g_cc_n, v_tangent.xyz);
    if (dot(ct, ct) > 1e-12) {
        ct = normalize(ct);
        vec3 cb = cross(g_cc_n, ct) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
        vec3 ctn = texture(u_clearcoat_normal_tex,
                           (u_clearcoat_normal_xf * vec3(CLEARCOAT_NORMAL_UV, 1.0)).xy).rgb;
        ctn = ctn * 2.0 - 1.0;
        ctn.xy *= u_clearcoat_normal_scale;
        g_cc_n = normalize(mat3(ct, cb, g_cc_n) * ctn);
    }
#endif
#ifdef DOUBLE_SIDED
    g_cc_n = gl_FrontFacing ? g_cc_n : -g_cc_n;
#endif
    float cca = max(cc.y * cc.y, 1e-3);
    g_cc_a2 = cca * cca;
    float ccx = 1.0 - max(dot(g_cc_n, V), 0.0);
    float ccx2 = ccx * ccx;
    g_cc_w = cc.x * (0.04 + 0.96 * ccx2 * ccx2 * ccx);  // fresnel_coat: F(0.04) at n.v
#endif
#ifdef SHEEN
    g_sheen = u_sheen.rgb;
    float sr = u_sheen.a;
#ifdef SHEEN_COLOR_TEX
    g_sheen *= texture(u_sheen_color_tex, (u_sheen_color_xf * vec3(SHEEN_COLOR_UV, 1.0)).xy).rgb;
#endif
#ifdef SHEEN_ROUGHNESS_TEX
    sr *= texture(u_sheen_roughness_tex,
                  (u_sheen_roughness_xf * vec3(SHEEN_ROUGHNESS_UV, 1.0)).xy).a;
#endif
    g_sheen_r = sr;
    g_sheen_a = max(sr, 0.07) * max(sr, 0.07);
    g_sheen_ev = max(max(g_sheen.r, g_sheen.g), g_sheen.b) * sheen_e(max(dot(N, V), 1e-4));
#endif
"""


def layer_names(m: MaterialData) -> tuple[str, ...]:
    """The layers a material draws: a clearcoat of factor 0, or a sheen of colour 0, is
    none (the specs: the layer is disabled)."""
    if m.unlit:
        return ()
    names = []
    if m.layers.clearcoat > 0.0:
        names.append("CLEARCOAT")
    if max(m.layers.sheen_color) > 0.0:
        names.append("SHEEN")
    if m.layers.transmission > 0.0:
        names.append("TRANSMISSION")
        if m.layers.thickness > 0.0 and m.layers.attenuation_distance < float("inf"):
            names.append("VOLUME")
    return tuple(names)


def env_term(layers: tuple[str, ...], env: bool) -> str:
    """The environment line of the glTF program, the layers over it when there are any."""
    if not env:
        return ""
    term = ENV_TERM.format(roughness="rm.x")
    if layers:  # the clearcoat and sheen over the base's environment light
        term = term.replace("lo += env_light(", "lo += layered_env(env_light(")
        term = term.replace(");", "), N, V);")
    return term
