"""The service's glTF metallic-roughness BRDF as a Mitsuba 3 BSDF (`cubeprobe_gltf`), written
from docs/gltf.md ("The metallic-roughness BRDF") and the glTF 2.0 spec (Appendix B), never
importing renderer/. Importing it as tests.reference.brdf imports Mitsuba and sets its
variant first (tests/reference/__init__.py).

The spec's complete model, mix(dielectric_brdf, metal_brdf, metallic), Schlick on v.h:

    f  = (1 - m) [(1 - Fd) base / pi + Fd S cd]  +  m Fm S cm
    Fd = 0.04 + 0.96 (1 - VdotH)^5,   Fm = base + (1 - base) (1 - VdotH)^5
    S  = D * Vis,  D = a2 / (pi (NdotH^2 (a2 - 1) + 1)^2),  a = roughness^2       (GGX)
    Vis = 0.5 / (NdotL sqrt(NdotV^2 (1 - a2) + a2) + NdotV sqrt(NdotL^2 (1 - a2) + a2))

with each specular lobe's multiple-scattering energy compensation (Turquin 2019) `cd = 1 +
0.04 k`, `cm = 1 + base k`, `k = 1 / Ess(NdotV) - 1`, Ess the single-scattering GGX albedo
at F0 = 1 (`ess_row`). The compensation depends on the view alone, so with it the BRDF is
neither reciprocal nor energy-conserving, on purpose: `compensate=False` gives the plain
single-scattering model (test_brdf.py checks that one's reciprocity).

Surfaces are two-sided (README): the lobe is mirrored to whichever side `wi` is on.
`eval` returns f * |cos(wo)|, as Mitsuba's BSDFs do. Sampling is a mixture of GGX normal
sampling (Mitsuba's own microfacet sampler) and cosine-weighted hemisphere sampling; its pdf
only steers the noise, never the mean.
"""

from __future__ import annotations

import math
from functools import lru_cache

import mitsuba as mi
import numpy as np

DIELECTRIC_F0 = 0.04
Vec = tuple[float, float, float]

# The service reads Ess from a 64 x 64 split-sum table, bilinearly, at texel centres (clamped
# to the edge): n.v and roughness stop half a texel short of 0 and 1 (roughness 1 reads the
# Ess of 0.992, 2% above; docs/gltf.md). The reference models those texel positions, not the
# table's values: each Ess below is its own quadrature at a texel centre.
TABLE = 64
CENTRES = (np.arange(TABLE) + 0.5) / TABLE


@lru_cache(maxsize=16)
def _ess_at_centres(row: int, points: int = 600, phis: int = 128) -> np.ndarray:
    """Ess at each n.v texel centre, for the roughness of texel row `row`: the integral over
    the half vector h of D Vis (n.l) 4 (v.h) dh, midpoint rule in (theta_h, phi_h) with
    theta_h dense near 0 where D peaks (phi over half the circle: the lobe is symmetric)."""
    rough = float(CENTRES[row])
    alpha = max(rough * rough, 1e-4)
    a2 = alpha * alpha
    s = (np.arange(points) + 0.5) / points
    th = (0.5 * math.pi * s**3)[:, None]
    dth = (0.5 * math.pi * 3 * s**2 / points)[:, None]
    ph = ((np.arange(phis) + 0.5) * math.pi / phis)[None, :]
    hx, hz = np.sin(th) * np.cos(ph), np.cos(th) + 0 * ph  # v in the xz plane: h.y unused
    d = a2 / (math.pi * (hz * hz * (a2 - 1) + 1) ** 2)
    weight = d * np.sin(th) * dth * (2 * math.pi / phis)  # both halves of the circle
    out = np.empty(TABLE)
    for i, nv in enumerate(CENTRES):
        vh = hx * math.sqrt(1 - nv * nv) + hz * nv
        nl = 2 * vh * hz - nv
        ok = (nl > 0) & (vh > 0)
        nl = np.where(ok, nl, 0.0)
        g = nl * math.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nl * nl * (1 - a2) + a2)
        vis = 0.5 / np.maximum(g, 1e-30)
        out[i] = float(np.where(ok, weight * vis * nl * 4 * vh, 0.0).sum())
    out.setflags(write=False)
    return out


def ess_row(roughness: float) -> np.ndarray:
    """Ess at the 64 n.v texel centres for `roughness`, interpolated linearly between the two
    nearest roughness rows (clamped at the first and last), as the service's texture reads."""
    y = min(max(roughness * TABLE - 0.5, 0.0), TABLE - 1.0)
    j = min(int(y), TABLE - 2)
    t = y - j
    return np.asarray((1 - t) * _ess_at_centres(j) + t * _ess_at_centres(j + 1))


def ess_at(row: np.ndarray, n_dot_v: float) -> float:
    """Linear in n.v between texel centres, clamped to the first and last (the texture)."""
    x = min(max(n_dot_v * TABLE - 0.5, 0.0), TABLE - 1.0)
    i = min(int(x), TABLE - 2)
    t = x - i
    return float((1 - t) * row[i] + t * row[i + 1])


class GltfBSDF(mi.BSDF):
    def __init__(self, props: mi.Properties) -> None:
        mi.BSDF.__init__(self, props)
        c = props.get("base_color", mi.ScalarColor3f(0.8, 0.8, 0.8))
        self.base: Vec = (float(c[0]), float(c[1]), float(c[2]))
        self.roughness = float(props.get("roughness", 0.5))
        self.metallic = float(props.get("metallic", 0.0))
        self.compensate = bool(props.get("compensate", True))
        self.alpha = self.roughness * self.roughness
        self.ess = ess_row(self.roughness)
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
        s = d * vis
        k = 1.0 / max(ess_at(self.ess, n_v), 1e-3) - 1.0 if self.compensate else 0.0
        m = self.metallic
        fd = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * x5  # the dielectric layer's Fresnel
        dielectric = (1.0 - m) * fd * (1.0 + DIELECTRIC_F0 * k)
        kd = (1.0 - m) * (1.0 - fd) / math.pi  # the diffuse: uncompensated, under Fd
        r, gg, b = (
            kd * c + s * (dielectric + m * (c + (1.0 - c) * x5) * (1.0 + c * k)) for c in self.base
        )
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
        return (
            f"GltfBSDF[base={self.base}, roughness={self.roughness}, "
            f"metallic={self.metallic}, compensate={self.compensate}]"
        )


mi.register_bsdf("cubeprobe_gltf", lambda props: GltfBSDF(props))
