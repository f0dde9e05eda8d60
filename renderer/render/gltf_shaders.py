"""GLSL of the glTF metallic-roughness program, specialised per material and light count.

It shares the BRDF and the light loops with the request shader (shaders.py), and for a
material without textures computes exactly what that shader does, so a scene written as
request objects and as glTF renders the same bytes. Material features are `#define`s:
on llvmpipe a branch or a texture fetch costs per fragment, so unused ones are compiled out.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..gltf.model import MaterialData, TextureRef
from ..skylight.glsl import ENV_GLSL
from .layer_shaders import (
    LAYER_SETUP,
    LAYERS_ENV_GLSL,
    LAYERS_GLSL,
    SHEEN_UNIT,
    TRANSMISSION_OUTPUTS,
    env_term,
    layer_names,
)
from .shaders import BRDF_GLSL, DIELECTRIC_GLSL, light_code

VERTEX_FORMAT = (
    "3f 3f 4f 2f 2f 4f",
    "in_pos",
    "in_normal",
    "in_tangent",
    "in_uv0",
    "in_uv1",
    "in_color",
)
FLOATS_PER_VERTEX = 18

# Texture units, one per texture slot of a material: the core's 0..4, the layers' from 10
# (5..8 are the environment, DFG table, shadow atlas and sky image, 9 the sheen table).
CORE_SLOTS = ("base", "mr", "normal", "occlusion", "emissive")
LAYER_SLOTS = (
    "specular",  # A
    "specular_color",  # RGB
    "clearcoat",  # R
    "clearcoat_roughness",  # G
    "clearcoat_normal",
    "sheen_color",  # RGB
    "sheen_roughness",  # A
    "transmission",  # R
    "thickness",  # G
)
SLOTS = CORE_SLOTS + LAYER_SLOTS
UNITS = {slot: unit for unit, slot in enumerate(CORE_SLOTS)}
UNITS.update({slot: SHEEN_UNIT + 1 + unit for unit, slot in enumerate(LAYER_SLOTS)})
SRGB_SLOTS = frozenset({"base", "emissive", "specular_color", "sheen_color"})  # colour data

GLTF_VS = """
#version 330
uniform mat4 u_viewproj;
in vec3 in_pos;
in vec3 in_normal;
in vec4 in_tangent;
in vec2 in_uv0;
in vec2 in_uv1;
in vec4 in_color;
out vec3 v_pos;
out vec3 v_normal;
out vec4 v_tangent;
out vec2 v_uv0;
out vec2 v_uv1;
out vec4 v_color;
void main() {
    v_pos = in_pos;
    v_normal = in_normal;
    v_tangent = in_tangent;
    v_uv0 = in_uv0;
    v_uv1 = in_uv1;
    v_color = in_color;
    gl_Position = u_viewproj * vec4(in_pos, 1.0);
}
"""

_FS = """
#version 330
{defines}
const float PI = 3.14159265358979;
uniform float u_exposure;
uniform vec3 u_eye;
uniform vec3 u_ambient;
uniform sampler2D u_dfg;         // the split-sum table, x: NdotV, y: roughness
uniform vec4 u_base_factor;
uniform vec2 u_rm_factor;        // roughness, metallic
uniform vec3 u_emissive_factor;  // times KHR_materials_emissive_strength
uniform float u_normal_scale;
uniform float u_occlusion_strength;
uniform float u_alpha_cutoff;
uniform sampler2D u_base_tex;
uniform sampler2D u_mr_tex;
uniform sampler2D u_normal_tex;
uniform sampler2D u_occlusion_tex;
uniform sampler2D u_emissive_tex;
uniform mat3 u_base_xf;          // KHR_texture_transform of each slot, on (u, v, 1)
uniform mat3 u_mr_xf;
uniform mat3 u_normal_xf;
uniform mat3 u_occlusion_xf;
uniform mat3 u_emissive_xf;
uniform float u_f0;              // ((ior - 1) / (ior + 1))^2
uniform vec3 u_specular_color;   // KHR_materials_specular
uniform float u_specular;
uniform vec2 u_clearcoat;        // factor, roughness
uniform float u_clearcoat_normal_scale;
uniform vec4 u_sheen;            // colour, roughness
uniform float u_transmission;
uniform vec4 u_attenuation;      // colour, thickness / attenuation distance
{layer_samplers}
{dielectric}
{uniforms}
{env_glsl}
in vec3 v_pos;
in vec3 v_normal;
in vec4 v_tangent;
in vec2 v_uv0;
in vec2 v_uv1;
in vec4 v_color;
{outputs}
{layers_glsl}
{brdf}
{layers_env}
void main() {{
    vec4 base = u_base_factor * v_color;
#ifdef BASE_TEX
    base *= texture(u_base_tex, (u_base_xf * vec3(BASE_UV, 1.0)).xy);
#endif
#ifdef MASK
    if (base.a < u_alpha_cutoff) discard;
#endif
#ifdef BLEND
    float alpha = base.a;
#else
    float alpha = 1.0;
#endif
#ifdef UNLIT
    f_color = vec4(u_exposure * base.rgb, alpha);
#else
    vec3 V = normalize(u_eye - v_pos);
    vec3 N = normalize(v_normal);
#ifdef NORMAL_TEX
    vec3 t = v_tangent.xyz - N * dot(N, v_tangent.xyz);
    if (dot(t, t) > 1e-12) {{  // a degenerate tangent frame keeps the vertex normal
        t = normalize(t);
        vec3 b = cross(N, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
        vec3 tn = texture(u_normal_tex, (u_normal_xf * vec3(NORMAL_UV, 1.0)).xy).rgb * 2.0 - 1.0;
        tn.xy *= u_normal_scale;
        N = normalize(mat3(t, b, N) * tn);
    }}
#endif
#ifdef DOUBLE_SIDED
    N = gl_FrontFacing ? N : -N;  // the back of a double-sided surface faces the other way
#endif
    vec2 rm = u_rm_factor;
#ifdef MR_TEX
    rm *= texture(u_mr_tex, (u_mr_xf * vec3(MR_UV, 1.0)).xy).gb;
#endif
    float metal = rm.y;
    d_f0 = u_f0 * u_specular_color;
#ifdef SPECULAR_COLOR_TEX
    d_f0 *= texture(u_specular_color_tex,
                    (u_specular_color_xf * vec3(SPECULAR_COLOR_UV, 1.0)).xy).rgb;
#endif
    d_f0 = min(d_f0, vec3(1.0));
    d_w = u_specular;
#ifdef SPECULAR_TEX
    d_w *= texture(u_specular_tex, (u_specular_xf * vec3(SPECULAR_UV, 1.0)).xy).a;
#endif
{layer_setup}
    float a = max(rm.x * rm.x, 1e-3);
    float a2 = a * a;
    vec3 diffuse = base.rgb * (1.0 - metal) / PI;
#ifdef TRANSMISSION
    float tr = u_transmission;
#ifdef TRANSMISSION_TEX
    tr *= texture(u_transmission_tex, (u_transmission_xf * vec3(TRANSMISSION_UV, 1.0)).xy).r;
#endif
    diffuse *= 1.0 - tr;  // mix(diffuse, specular_btdf, transmission)
#endif
    float NdotV = max(dot(N, V), 1e-4);
    float gv = sqrt(NdotV * NdotV * (1.0 - a2) + a2);
    vec3 s0, s1, cd;
    lobes(base.rgb, metal, NdotV, rm.x, s0, s1, cd);
    vec3 lo = u_ambient * base.rgb;
{env}
#ifdef OCCLUSION_TEX
    float ao = texture(u_occlusion_tex, (u_occlusion_xf * vec3(OCCLUSION_UV, 1.0)).xy).r;
    lo *= 1.0 + u_occlusion_strength * (ao - 1.0);  // darkens ambient and environment light
#endif
{body}
    vec3 emissive = u_emissive_factor;
#ifdef EMISSIVE_TEX
    emissive *= texture(u_emissive_tex, (u_emissive_xf * vec3(EMISSIVE_UV, 1.0)).xy).rgb;
#endif
#ifdef TRANSMISSION
    f_color = vec4(u_exposure * (lo + emissive) * alpha, alpha);  // premultiplied
    f_trans = vec4(1.0 - alpha + alpha * transmittance(base.rgb, metal, tr, NdotV, rm.x), 1.0);
#else
    f_color = vec4(u_exposure * (lo + emissive), alpha);
#endif
#endif
}}
"""


@dataclass(frozen=True)
class Variant:
    """What a material compiles in: its texture slots with their UV sets, and its modes."""

    textures: tuple[tuple[str, int], ...]  # (slot, texcoord)
    alpha_mode: str
    double_sided: bool
    unlit: bool
    layers: tuple[str, ...] = ()  # "CLEARCOAT", "SHEEN": compiled in when present


def material_textures(m: MaterialData) -> dict[str, TextureRef]:
    refs = {
        "base": m.base_color_texture,
        "mr": m.metallic_roughness_texture,
        "normal": m.normal_texture,
        "occlusion": m.occlusion_texture,
        "emissive": m.emissive_texture,
        "specular": m.layers.specular_texture,
        "specular_color": m.layers.specular_color_texture,
    }
    lay = m.layers
    if "CLEARCOAT" in layer_names(m):
        refs["clearcoat"] = lay.clearcoat_texture
        refs["clearcoat_roughness"] = lay.clearcoat_roughness_texture
        refs["clearcoat_normal"] = lay.clearcoat_normal_texture
    if "SHEEN" in layer_names(m):
        refs["sheen_color"] = lay.sheen_color_texture
        refs["sheen_roughness"] = lay.sheen_roughness_texture
    if "TRANSMISSION" in layer_names(m):
        refs["transmission"] = lay.transmission_texture
    if "VOLUME" in layer_names(m):
        refs["thickness"] = lay.thickness_texture
    if m.unlit:  # KHR_materials_unlit: only the base colour counts
        refs = {"base": m.base_color_texture}
    return {slot: ref for slot, ref in refs.items() if ref is not None}


def variant(m: MaterialData) -> Variant:
    return Variant(
        tuple((slot, ref.texcoord) for slot, ref in material_textures(m).items()),
        m.alpha_mode,
        m.double_sided,
        m.unlit,
        layer_names(m),
    )


def gltf_fs(
    v: Variant, counts: tuple[int, int, int], *, shadows: bool = False, env: bool = False
) -> str:
    """The fragment shader of one variant; `counts`: directional, point and spot lights."""
    defines = [
        f"#define {slot.upper()}_TEX\n#define {slot.upper()}_UV v_uv{tc}" for slot, tc in v.textures
    ]
    if v.alpha_mode in ("MASK", "BLEND"):
        defines.append(f"#define {v.alpha_mode}")
    if v.double_sided:
        defines.append("#define DOUBLE_SIDED")
    defines += [f"#define {name}" for name in v.layers]
    if v.layers:
        defines.append("#define LAYERS")
    if v.unlit:
        defines.append("#define UNLIT")
        uniforms, body = "", ""
        env = False
    else:
        uniforms, body = light_code(*counts, shadows)
    return _FS.format(
        defines="\n".join(defines),
        uniforms=uniforms,
        body=body,
        brdf=BRDF_GLSL,
        dielectric=DIELECTRIC_GLSL,
        env_glsl=ENV_GLSL if env else "",
        env=env_term(v.layers, env),
        layer_samplers="\n".join(
            f"uniform sampler2D u_{t}_tex;\nuniform mat3 u_{t}_xf;" for t in LAYER_SLOTS
        ),
        layers_glsl=LAYERS_GLSL if v.layers else "",
        outputs=TRANSMISSION_OUTPUTS if "TRANSMISSION" in v.layers else "out vec4 f_color;",
        layers_env=LAYERS_ENV_GLSL if v.layers and env else "",
        layer_setup=LAYER_SETUP if v.layers else "",
    )
