"""GLSL of the environment term, shared by the request and glTF scene programs.

Diffuse: irradiance E(n) from SH9 interpolated in the irradiance volume at the fragment
(volume.py; coefficients premultiplied on the CPU by the cosine
lobe's band factors and the basis constants, so the shader evaluates bare polynomials).
Specular: the GGX-prefiltered cube at lod = roughness * (levels - 1) times the split-sum
F0 * A + B (renderer/ibl/dfg.py) of each lobe, energy-compensated (shaders.py, lobes). As in
the glTF spec's mix(dielectric, metal, metallic), the diffuse part (already times 1 -
metallic) is weighted by the dielectric's 1 - d_w max(cd (d_f0 A + B)) (shaders.py), so a
uniform environment is returned exactly by a white dielectric (the furnace test). u_dfg is
declared by the scene programs, which read it for every light too.
"""

from __future__ import annotations

ENV_UNIT = 5  # texture unit of the environment cube (glTF materials use 0..4)
DFG_UNIT = 6  # the split-sum table (the shadow atlas is 7)
VOLUME_UNIT = 8  # the irradiance volume (volume.py): 9 slabs of SH coefficients along z

ENV_GLSL = """
uniform sampler3D u_vol;
uniform vec3 u_vol_lo;     // the grid's first point
uniform vec3 u_vol_scale;  // (points - 1) / (last - first) per axis
uniform vec3 u_vol_dims;   // points per axis
uniform float u_vol_bias;  // read this far along the normal (volume.py, Volume.bias)
uniform samplerCube u_env;
uniform float u_env_lod;   // levels - 1 of the prefiltered chain
uniform float u_sky_light;
vec3 vol_sh(vec3 t, float k) {  // coefficient k at grid coordinate t (texel centres)
    return texture(u_vol, vec3(t.xy, (t.z + k * u_vol_dims.z) / (9.0 * u_vol_dims.z))
        / vec3(u_vol_dims.xy, 1.0)).rgb;
}
vec3 env_light(vec3 P, vec3 N, vec3 V, float NdotV, float roughness, vec3 s0, vec3 s1,
               vec3 cd, vec3 diffuse) {
    // clamped to the first and last texel centres: never across a slab or off the grid
    vec3 t = (P + u_vol_bias * N - u_vol_lo) * u_vol_scale + 0.5;
    t = clamp(t, vec3(0.5), u_vol_dims - 0.5);
    vec3 E = vol_sh(t, 0.0) + vol_sh(t, 1.0) * N.y + vol_sh(t, 2.0) * N.z
        + vol_sh(t, 3.0) * N.x + vol_sh(t, 4.0) * (N.x * N.y) + vol_sh(t, 5.0) * (N.y * N.z)
        + vol_sh(t, 6.0) * (3.0 * N.z * N.z - 1.0) + vol_sh(t, 7.0) * (N.x * N.z)
        + vol_sh(t, 8.0) * (N.x * N.x - N.y * N.y);
    vec3 pre = textureLod(u_env, reflect(-V, N), roughness * u_env_lod).rgb;
    vec2 ab = texture(u_dfg, vec2(NdotV, roughness)).rg;
    vec3 spec = s0 * ab.x + (s0 + s1) * ab.y;  // both lobes, energy-compensated (lobes())
    vec3 fd = (d_f0 * ab.x + ab.y) * cd;  // the dielectric layer's, over the diffuse
    float spec_d = d_w * max(max(fd.r, fd.g), fd.b);
    return u_sky_light * ((1.0 - spec_d) * diffuse * max(E, vec3(0.0)) + spec * pre);
}
"""
