"""The reference's own checks (issue 19): its BRDF conserves energy and is reciprocal, its
sampling agrees with its eval (what the path tracer's estimates rest on), and Mitsuba's
path integrator with it passes the furnace test."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

import tests.reference.brdf  # noqa: F401  (registers cubeprobe_gltf)

WHITE = mi.ScalarColor3f(1.0, 1.0, 1.0)


def _bsdf(roughness: float, metallic: float) -> mi.BSDF:
    return mi.load_dict(
        {
            "type": "cubeprobe_gltf",
            "base_color": WHITE,
            "roughness": roughness,
            "metallic": metallic,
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


# (roughness, metallic). White metals conserve energy (single scattering loses some);
# white dielectrics gain a little away from normal incidence: the service's 1 - F(VdotH)
# weighting of the diffuse lobe (brdf.diffuse_weight) takes less than the specular lobe
# adds (1.017 at 57 degrees, 1.14 at 74 degrees for roughness 0.3: docs/lighting.md).
CASES = [(0.3, 1.0), (0.6, 1.0), (1.0, 0.0), (0.3, 0.0)]


@pytest.mark.parametrize("roughness,metallic", CASES)
def test_energy_is_conserved_and_sampling_matches_eval(roughness: float, metallic: float) -> None:
    bsdf, ctx = _bsdf(roughness, metallic), mi.BSDFContext()
    for theta in (0.2, 1.0):
        a = albedo(bsdf, theta)
        bound = 1.002 if metallic == 1.0 or theta < 0.5 else 1.03  # 0.2%: quadrature error
        assert 0.75 < a <= bound, a  # a rough white metal loses up to ~20% (one scattering)
        si, m, acc = _si(theta), 48, 0.0
        for u in (np.arange(m) + 0.5) / m:
            for v in (np.arange(m) + 0.5) / m:
                _, w = bsdf.sample(ctx, si, float(u), mi.Point2f(float(v), float((u * 7.31) % 1)))
                acc += w[1]
        # the sampled weights' mean is the same integral (stratified, so a few percent)
        assert acc / m**2 == pytest.approx(a, rel=0.04)


def test_brdf_is_reciprocal_and_two_sided() -> None:
    bsdf, ctx = _bsdf(0.4, 0.3), mi.BSDFContext()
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


def test_furnace() -> None:
    """A white rough sphere in a uniform sky of radiance 1, through Mitsuba's path
    integrator at depth 2 (no occlusion: the sphere is convex): the radiance towards the
    camera is the BRDF's directional albedo."""
    scene = mi.load_dict(
        {
            "type": "scene",
            "ball": {
                "type": "sphere",
                "radius": 1.0,
                "bsdf": {
                    "type": "cubeprobe_gltf",
                    "base_color": WHITE,
                    "roughness": 1.0,
                    "metallic": 0.0,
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
    expected = albedo(_bsdf(1.0, 0.0), 0.0)
    assert acc / spp == pytest.approx(expected, rel=0.02)
