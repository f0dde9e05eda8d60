"""GLSL of the environment term, shared by the request and glTF scene programs.

Diffuse: irradiance E(n) from SH9 (coefficients premultiplied on the CPU by the cosine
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

ENV_GLSL = """
uniform vec3 u_env_sh[9];
uniform samplerCube u_env;
uniform float u_env_lod;   // levels - 1 of the prefiltered chain
uniform float u_sky_light;
vec3 env_light(vec3 N, vec3 V, float NdotV, float roughness, vec3 s0, vec3 s1, vec3 cd,
               vec3 diffuse) {
    vec3 E = u_env_sh[0] + u_env_sh[1] * N.y + u_env_sh[2] * N.z + u_env_sh[3] * N.x
        + u_env_sh[4] * (N.x * N.y) + u_env_sh[5] * (N.y * N.z)
        + u_env_sh[6] * (3.0 * N.z * N.z - 1.0) + u_env_sh[7] * (N.x * N.z)
        + u_env_sh[8] * (N.x * N.x - N.y * N.y);
    vec3 pre = textureLod(u_env, reflect(-V, N), roughness * u_env_lod).rgb;
    vec2 ab = texture(u_dfg, vec2(NdotV, roughness)).rg;
    vec3 spec = s0 * ab.x + (s0 + s1) * ab.y;  // both lobes, energy-compensated (lobes())
    vec3 fd = (d_f0 * ab.x + ab.y) * cd;  // the dielectric layer's, over the diffuse
    float spec_d = d_w * max(max(fd.r, fd.g), fd.b);
    return u_sky_light * ((1.0 - spec_d) * diffuse * max(E, vec3(0.0)) + spec * pre);
}
"""
