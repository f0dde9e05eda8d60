"""The service's glTF metallic-roughness BRDF as a Mitsuba 3 BSDF (`cubeprobe_gltf`), written
from the README ("Shading") and the glTF 2.0 spec (Appendix B), never importing renderer/.
Importing it as tests.reference.brdf imports Mitsuba and sets its variant first
(tests/reference/__init__.py).

    f = diffuse_weight * base * (1 - metallic) / pi  +  F * D * Vis
    D   = a2 / (pi * (NdotH^2 (a2 - 1) + 1)^2),  a = roughness^2        (GGX)
    Vis = 0.5 / (NdotL sqrt(NdotV^2 (1 - a2) + a2) + NdotV sqrt(NdotL^2 (1 - a2) + a2))
    F   = F0 + (1 - F0) (1 - VdotH)^5,  F0 = mix(0.04, base, metallic)  (Schlick)

Surfaces are two-sided (README): the lobe is mirrored to whichever side `wi` is on.
`eval` returns f * |cos(wo)|, as Mitsuba's BSDFs do. Sampling is a mixture of GGX normal
sampling (Mitsuba's own microfacet sampler) and cosine-weighted hemisphere sampling; its pdf
only steers the noise, never the mean.
"""

from __future__ import annotations

import math

import mitsuba as mi

DIELECTRIC_F0 = 0.04
Vec = tuple[float, float, float]


def diffuse_weight(f: Vec, f0: Vec, base: Vec, metallic: float) -> Vec:
    """The factor on Lambert's `base * (1 - metallic) / pi`, per channel: the one place the
    reference follows the service's choice of how diffuse and specular share the energy.

    Today's service weights the diffuse lobe by 1 - F(VdotH), the Schlick Fresnel `f` of the
    specular lobe (its shader; its sky term uses the hemispherical 1 - (F0 A + B)). The glTF
    spec's complete model (a mix of the dielectric and metal BRDFs) weights it by
    1 - F_dielectric(VdotH), Schlick with F0 = 0.04, instead: change this function when the
    service changes, and nothing else here."""
    return (1.0 - f[0], 1.0 - f[1], 1.0 - f[2])


class GltfBSDF(mi.BSDF):
    def __init__(self, props: mi.Properties) -> None:
        mi.BSDF.__init__(self, props)
        c = props.get("base_color", mi.ScalarColor3f(0.8, 0.8, 0.8))
        self.base: Vec = (float(c[0]), float(c[1]), float(c[2]))
        self.roughness = float(props.get("roughness", 0.5))
        self.metallic = float(props.get("metallic", 0.0))
        self.alpha = self.roughness * self.roughness
        m = self.metallic
        f0 = [DIELECTRIC_F0 * (1.0 - m) + b * m for b in self.base]
        self.f0: Vec = (f0[0], f0[1], f0[2])
        self.ggx = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, max(self.alpha, 1e-3), False)
        # the chance of sampling the specular lobe: more for metals and smooth surfaces
        self.p_spec = min(0.9, max(0.1, 0.25 + 0.5 * self.metallic + 0.25 * (1 - self.roughness)))
        flags = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
        dflags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
        self.m_components = [flags, dflags]
        self.m_flags = flags | dflags

    # -- the BRDF (plain floats: a scalar Dr.Jit call per operation costs more than the maths)
    def brdf(self, wi: Vec, wo: Vec) -> Vec:
        """f(wi, wo) in the local frame (z = the normal), both on the +z side."""
        n_v = max(wi[2], 1e-4)
        n_l = max(wo[2], 0.0)
        hx, hy, hz = wi[0] + wo[0], wi[1] + wo[1], wi[2] + wo[2]
        hl = math.sqrt(hx * hx + hy * hy + hz * hz) or 1.0
        n_h = max(hz / hl, 0.0)
        v_h = max((wi[0] * hx + wi[1] * hy + wi[2] * hz) / hl, 0.0)
        a2 = self.alpha * self.alpha
        dd = n_h * n_h * (a2 - 1.0) + 1.0
        d = a2 / (math.pi * dd * dd)
        g = n_l * math.sqrt(n_v * n_v * (1.0 - a2) + a2) + n_v * math.sqrt(
            n_l * n_l * (1.0 - a2) + a2
        )
        vis = 0.5 / max(g, 1e-12)
        x5 = (1.0 - v_h) ** 5
        f = tuple(f0 + (1.0 - f0) * x5 for f0 in self.f0)
        w = diffuse_weight((f[0], f[1], f[2]), self.f0, self.base, self.metallic)
        kd = (1.0 - self.metallic) / math.pi
        r, gg, b = (w[k] * self.base[k] * kd + f[k] * d * vis for k in range(3))
        return (r, gg, b)

    @staticmethod
    def _sides(wi: mi.Vector3f, wo: mi.Vector3f) -> tuple[Vec, Vec] | None:
        """Both mirrored to the +z side when wi is below (two-sided); None unless on one side."""
        s = -1.0 if wi.z < 0 else 1.0
        a, b = (wi.x, wi.y, wi.z * s), (wo.x, wo.y, wo.z * s)
        return (a, b) if a[2] > 0 and b[2] > 0 else None

    def _pdf(self, wi: Vec, wo: Vec) -> float:
        hx, hy, hz = wi[0] + wo[0], wi[1] + wo[1], wi[2] + wo[2]
        hl = math.sqrt(hx * hx + hy * hy + hz * hz) or 1.0
        h = mi.Vector3f(hx / hl, hy / hl, hz / hl)
        p_h = self.ggx.pdf(mi.Vector3f(*wi), h)  # D(h) cos(h), sample_visible off
        o_h = (wo[0] * hx + wo[1] * hy + wo[2] * hz) / hl
        p_spec = p_h / max(4.0 * o_h, 1e-12)
        p_diff = wo[2] / math.pi
        return float(self.p_spec * p_spec + (1.0 - self.p_spec) * p_diff)

    # -- Mitsuba's interface ---------------------------------------------------------------
    def eval(self, ctx, si, wo, active=True):
        sides = self._sides(si.wi, wo)
        if sides is None:
            return mi.Color3f(0.0)
        f = self.brdf(*sides)
        c = sides[1][2]
        return mi.Color3f(f[0] * c, f[1] * c, f[2] * c)

    def pdf(self, ctx, si, wo, active=True):
        sides = self._sides(si.wi, wo)
        return 0.0 if sides is None else self._pdf(*sides)

    def eval_pdf(self, ctx, si, wo, active=True):
        sides = self._sides(si.wi, wo)
        if sides is None:
            return mi.Color3f(0.0), 0.0
        f, c = self.brdf(*sides), sides[1][2]
        return mi.Color3f(f[0] * c, f[1] * c, f[2] * c), self._pdf(*sides)

    def sample(self, ctx, si, sample1, sample2, active=True):
        s = -1.0 if si.wi.z < 0 else 1.0
        wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * s)
        bs = mi.BSDFSample3f()
        if sample1 < self.p_spec:
            m, _ = self.ggx.sample(wi, sample2)
            wo = mi.reflect(wi, m)
            bs.sampled_component = 0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
        else:
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            bs.sampled_component = 1
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
        a, b = (wi.x, wi.y, wi.z), (wo.x, wo.y, wo.z)
        if a[2] <= 0 or b[2] <= 0:
            bs.pdf = 0.0
            return bs, mi.Color3f(0.0)
        pdf = self._pdf(a, b)
        f = self.brdf(a, b)
        k = b[2] / pdf if pdf > 0 else 0.0
        bs.wo = mi.Vector3f(b[0], b[1], b[2] * s)
        bs.pdf = pdf
        bs.eta = 1.0
        return bs, mi.Color3f(f[0] * k, f[1] * k, f[2] * k)

    def traverse(self, callback):
        pass

    def to_string(self) -> str:
        return f"GltfBSDF[base={self.base}, roughness={self.roughness}, metallic={self.metallic}]"


mi.register_bsdf("cubeprobe_gltf", lambda props: GltfBSDF(props))
