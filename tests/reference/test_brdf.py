"""The reference's own checks (issue 19): its BRDF keeps the energy the compensated model
promises (a white metal about 1), its single-scattering part is reciprocal, its Ess agrees
with eval's albedo, its sampling agrees with its eval (what the path tracer's estimates rest
on), and Mitsuba's path integrator with it passes the furnace test."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from tests.reference.brdf import ess_at, ess_row  # registers cubeprobe_gltf

WHITE = mi.ScalarColor3f(1.0, 1.0, 1.0)


def _bsdf(roughness: float, metallic: float, compensate: bool = True) -> mi.BSDF:
    return mi.load_dict(
        {
            "type": "cubeprobe_gltf",
            "base_color": WHITE,
            "roughness": roughness,
            "metallic": metallic,
            "compensate": compensate,
        }
    )


def _si(theta: float) -> mi.SurfaceInteraction3f:
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(math.sin(theta), 0.0, math.cos(theta))
    return si


def albedo(bsdf: mi.BSDF, theta: float, n: int = 48) -> float:
    """Directional albedo (green channel) by midpoint quadrature in (theta, phi)."""
    ctx, si, total = mi.BSDFContext(), _si(theta), 0.0
    for t in (np.arange(n) + 0.5) * (math.pi / 2) / n:
        st, ct = math.sin(t), math.cos(t)
        for phi in (np.arange(4 * n) + 0.5) * math.pi / (2 * n):
            wo = mi.Vector3f(st * math.cos(phi), st * math.sin(phi), ct)
            total += bsdf.eval(ctx, si, wo)[1] * st  # eval is f * cos
    return total * (math.pi / (2 * n)) ** 2


# (roughness, metallic, lowest albedo). With the energy compensation a white metal keeps its
# energy (1 within the quadrature's 0.2%), except at roughness 1, which reads the Ess of
# roughness 0.992 (the table's last texel row): 2.5% low. White dielectrics gain a little
# away from normal incidence: 1 - F_dielectric(VdotH) takes less from the diffuse lobe than
# the specular lobe adds (1.017 at 57 degrees for roughness 0.3: docs/lighting.md).
CASES = [(0.3, 1.0, 0.998), (0.6, 1.0, 0.998), (1.0, 1.0, 0.97), (1.0, 0.0, 0.95), (0.3, 0.0, 0.99)]


@pytest.mark.parametrize("roughness,metallic,lowest", CASES)
def test_energy_and_sampling_matches_eval(roughness: float, metallic: float, lowest: float) -> None:
    bsdf, ctx = _bsdf(roughness, metallic), mi.BSDFContext()
    for theta in (0.2, 1.0):
        a = albedo(bsdf, theta)
        bound = 1.002 if metallic == 1.0 or theta < 0.5 else 1.03  # 0.2%: quadrature error
        assert lowest < a <= bound, a
        si, m, acc = _si(theta), 48, 0.0
        for u in (np.arange(m) + 0.5) / m:
            for v in (np.arange(m) + 0.5) / m:
                _, w = bsdf.sample(ctx, si, float(u), mi.Point2f(float(v), float((u * 7.31) % 1)))
                acc += w[1]
        # the sampled weights' mean is the same integral (stratified, so a few percent)
        assert acc / m**2 == pytest.approx(a, rel=0.04)


@pytest.mark.parametrize("roughness", [0.3, 0.6])
def test_ess_is_the_uncompensated_white_metals_albedo(roughness: float) -> None:
    """Ess (a half-vector quadrature, brdf.ess_row) against eval's own directional albedo
    (a quadrature over the light direction) of the single-scattering white metal, and the
    compensation is 1 / Ess of the view alone there."""
    plain, comp = _bsdf(roughness, 1.0, False), _bsdf(roughness, 1.0)
    for theta in (0.2, 1.0):
        ess = ess_at(ess_row(roughness), math.cos(theta))
        assert albedo(plain, theta) == pytest.approx(ess, rel=2e-3)
        si, wo = _si(theta), dr.normalize(mi.Vector3f(-0.4, 0.3, 0.8))
        ctx = mi.BSDFContext()
        ratio = np.array(comp.eval(ctx, si, wo)) / np.array(plain.eval(ctx, si, wo))
        assert ratio == pytest.approx(1 / ess, rel=1e-6)


def test_brdf_is_reciprocal_and_two_sided() -> None:
    """Without the compensation (which depends on the view alone, so is not reciprocal)."""
    bsdf, ctx = _bsdf(0.4, 0.3, False), mi.BSDFContext()
    wi, wo = mi.Vector3f(0.3, -0.2, 0.93), mi.Vector3f(-0.5, 0.4, 0.77)
    wi, wo = dr.normalize(wi), dr.normalize(wo)
    si = mi.SurfaceInteraction3f()
    si.wi = wi
    f_io = np.array(bsdf.eval(ctx, si, wo)) / wo.z
    si.wi = wo
    f_oi = np.array(bsdf.eval(ctx, si, wi)) / wi.z
    assert f_io == pytest.approx(f_oi, rel=1e-5)
    si.wi = mi.Vector3f(wo.x, wo.y, -wo.z)  # from below: the mirrored lobe
    f_back = np.array(bsdf.eval(ctx, si, mi.Vector3f(wi.x, wi.y, -wi.z))) / wi.z
    assert f_back == pytest.approx(f_oi, rel=1e-5)
    assert not np.array(bsdf.eval(ctx, si, wi)).any()  # transmission: none


@pytest.mark.parametrize(("roughness", "metallic"), [(1.0, 0.0), (0.6, 1.0)])
def test_furnace(roughness: float, metallic: float) -> None:
    """A white rough sphere in a uniform sky of radiance 1, through Mitsuba's path
    integrator at depth 2 (no occlusion: the sphere is convex): the radiance towards the
    camera is the BRDF's directional albedo; for the compensated rough metal, about 1."""
    scene = mi.load_dict(
        {
            "type": "scene",
            "ball": {
                "type": "sphere",
                "radius": 1.0,
                "bsdf": {
                    "type": "cubeprobe_gltf",
                    "base_color": WHITE,
                    "roughness": roughness,
                    "metallic": metallic,
                },
            },
            "sky": {"type": "constant", "radiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}},
        }
    )
    integ = mi.load_dict({"type": "path", "max_depth": 2, "rr_depth": 1 << 20})
    spp = 2048
    sampler = mi.load_dict({"type": "independent", "sample_count": spp})
    sampler.seed(7, spp)
    ray = mi.Ray3f(mi.Point3f(0, 0, 5), mi.Vector3f(0, 0, -1))  # head on: wi = the normal
    acc = 0.0
    for _ in range(spp):
        value, _, _ = integ.sample(scene, sampler, ray)
        acc += value[1]
        sampler.advance()
    expected = albedo(_bsdf(roughness, metallic), 0.0)
    assert acc / spp == pytest.approx(expected, rel=0.02)
    if metallic == 1.0:
        assert acc / spp == pytest.approx(1.0, rel=0.02)
