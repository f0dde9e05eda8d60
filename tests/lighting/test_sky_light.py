"""Issue 10, sky light: the background lights the scene. A white Lambertian sphere under a
uniform sky reads the sky (the furnace test); a mirror sphere reflects the sky at the
analytic reflection directions; a closed room with a sun and a bright sky outside is lit
by neither, with or without bounces. References are numpy (tests/lighting/geometry.py)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.gltf.render_probe import MemoryScenes
from tests.lighting.geometry import hit_sphere, texel_directions
from tests.lighting.test_light_leaks import room_request
from tests.readers import levels_from_output

SKY = 0.6  # the furnace's uniform sky radiance
CENTRE, RADIUS = np.array([0.0, 0.0, -10.0]), 1.0  # 5.7 degrees across, seen from the origin


def linear_faces(body: dict[str, Any]) -> np.ndarray:
    """(6, n, n, 3) float64 linear radiance of a one-level rgba16f KTX2 render."""
    req = {k: v for k, v in body.items() if k != "layout"}  # png only
    req.update(format="ktx2", pixel="rgba16f", mipmaps=False)
    (level,) = levels_from_output("ktx2", "", render_request(validate_request(req)).data)
    return level[..., :3].astype(np.float64)


def sphere_request(
    n: int,
    material: dict[str, Any],
    background: dict[str, Any],
    centre: np.ndarray = CENTRE,
    **scene: Any,
) -> dict[str, Any]:
    sphere = {
        "type": "sphere",
        "center": centre.tolist(),
        "radius": RADIUS,
        "segments": [256, 128],
        "material": material,
    }
    return {
        "size": n,
        "scene": {"background": background, "ambient": [0, 0, 0], "objects": [sphere], **scene},
    }


def inner_texels(
    n: int, shrink: float, centre: np.ndarray = CENTRE
) -> tuple[np.ndarray, np.ndarray]:
    """(directions, mask) of texels whose ray hits a sphere `shrink` times smaller: away from
    the silhouette, where the tessellated and the analytic sphere disagree."""
    d = texel_directions(n)
    return d, np.isfinite(hit_sphere(np.zeros(3), d, centre, RADIUS * shrink))


@pytest.mark.parametrize("bounces", [0, 1])
def test_furnace_white_lambertian_sphere_reads_the_sky(bounces: int) -> None:
    body = sphere_request(
        128,
        {"color": [1, 1, 1], "roughness": 1.0, "metallic": 0.0},
        {"type": "color", "color": [SKY] * 3},
        bounces=bounces,
    )
    faces = linear_faces(body)
    _, on = inner_texels(128, 0.9)
    assert on.sum() > 100
    assert np.abs(faces[on] / SKY - 1.0).max() < 0.02
    body["scene"]["sky_light"] = 0.0  # not vacuous: without sky light the sphere is black
    assert linear_faces(body)[on].max() < 1e-3


def test_sky_light_scales_the_environment() -> None:
    body = sphere_request(
        64,
        {"color": [0.5, 0.5, 0.5], "roughness": 1.0},
        {"type": "color", "color": [SKY] * 3},
        sky_light=0.5,
        bounces=0,
    )
    _, on = inner_texels(64, 0.9)
    half = linear_faces(body)[on]
    body["scene"]["sky_light"] = 1.0
    full = linear_faces(body)[on]
    assert np.abs(half / full - 0.5).max() < 0.003
    # Half the sky's radiance times the albedo 0.5, plus the small (energy-compensated)
    # specular reflection of the sky, 2 to 3 percent of it at roughness 1.
    assert np.abs(half / (0.25 * SKY) - 1.0).max() < 0.03


def test_mirror_sphere_reflects_the_sky_at_the_analytic_directions() -> None:
    """Direction sky (radiance 0.5 d + 0.5): texel looking along d at normal m shows the sky
    at r = d - 2 (d.m) m. Not judged: texels whose reflection points back into the sphere as
    the probe sees it (the environment is the sky from the probe's position, README)."""
    n, centre = 64, np.array([0.0, 0.0, -3.0])  # 39 degrees across
    mirror = {"color": [1, 1, 1], "roughness": 0.0, "metallic": 1.0}
    faces = linear_faces(sphere_request(n, mirror, {"type": "direction"}, centre))
    d, on = inner_texels(n, 0.95, centre)
    t = hit_sphere(np.zeros(3), d, centre, RADIUS)
    m = (np.where(on, t, 0.0)[..., None] * d - centre) / RADIUS
    r = d - 2.0 * np.einsum("...k,...k->...", d, m)[..., None] * m
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    towards = centre / np.linalg.norm(centre)
    clear = np.einsum("...k,k->...", r, towards) < np.cos(np.radians(25.0))
    judged = on & clear
    assert judged.sum() > 300
    expected = 0.5 * r[judged] + 0.5
    err = np.abs(faces[judged] - expected)
    assert err.max() < 0.01, err.max()
    # The reflection really varies across the sphere (the test is not of a flat colour).
    assert np.ptp(expected, axis=0).min() > 0.5


def test_closed_room_is_lit_by_neither_sun_nor_sky_after_bounces() -> None:
    """With bounces the walls light each other (inter-reflection), so compare with the same
    room with no lights and a black sky: the sun and the bright sky add nothing."""
    sunny = room_request(True, 1, 32)
    sunny["scene"]["bounces"] = 1
    dark = room_request(True, 1, 32)
    dark["scene"]["bounces"] = 1
    dark["scene"]["lights"] = []
    dark["scene"]["background"] = {"type": "color", "color": [0, 0, 0]}
    lit, reference = linear_faces(sunny), linear_faces(dark)
    assert np.abs(lit - reference).max() < 2e-3
    # The bounce does light the room (it is not the ambient-only room of bounces 0) ...
    ambient_only = linear_faces({**dark, "scene": {**dark["scene"], "bounces": 0}})
    assert (reference > ambient_only + 1e-3).mean() > 0.5
    # ... and an open ceiling lets the sky in.
    roofless = room_request(True, 1, 32)
    roofless["scene"]["objects"] = [
        o for o in roofless["scene"]["objects"] if not (o.get("center", [0, 0])[1] > 3.0)
    ]
    assert len(roofless["scene"]["objects"]) == len(sunny["scene"]["objects"]) - 1
    assert np.abs(linear_faces(roofless) - lit).max() > 0.1


def test_lambertian_sphere_under_the_direction_sky() -> None:
    """Radiance 0.5 w + 0.5 gives irradiance pi (0.5 + n / 3) (the integral of w max(0, n.w)
    is 2 pi n / 3), so a white Lambertian surface reads 0.5 + n / 3: SH9's first two bands,
    each with its own cosine-lobe factor. The small GGX term (f0 0.04) adds under 0.02."""
    body = sphere_request(
        128,
        {"color": [1, 1, 1], "roughness": 1.0, "metallic": 0.0},
        {"type": "direction"},
        bounces=0,
    )
    faces = linear_faces(body)
    d, on = inner_texels(128, 0.9)
    t = hit_sphere(np.zeros(3), d, CENTRE, RADIUS)
    m = (np.where(on, t, 0.0)[..., None] * d - CENTRE) / RADIUS
    expected = 0.5 + m[on] / 3.0
    assert np.ptp(expected, axis=0).min() > 0.1  # the normals really vary
    assert np.abs(faces[on] - expected).max() < 0.02


def test_partly_metallic_sphere_under_a_uniform_sky_is_the_spec_mix() -> None:
    """The environment term of the glTF spec's mix(dielectric, metal, metallic): under a
    uniform sky L, (1 - m) base (1 - Sd) L for the diffuse under the dielectric layer, plus
    ((1 - m) Sd + m Sm) L for the lobes' reflection, Sd = (0.04 A + B) and Sm = (base A + B)
    each times its energy compensation; A and B by the quadrature of
    tests/ibl/test_brdf_lut.py. The blended-F0 shortcut weights the diffuse by 1 - (F0 A + B)
    instead: 10 to 20 percent darker here."""
    from tests.ibl.test_brdf_lut import dfg_quadrature

    base, metallic, rough = np.array([0.9, 0.6, 0.3]), 0.5, 0.5
    centre = np.array([0.0, 0.0, -6.0])  # 9.6 degrees across: little of the sky is hidden
    body = sphere_request(
        96,
        {"color": base.tolist(), "roughness": rough, "metallic": metallic},
        {"type": "color", "color": [SKY] * 3},
        centre,
        bounces=0,
    )
    faces = linear_faces(body)
    d, on = inner_texels(96, 0.9, centre)
    t = hit_sphere(np.zeros(3), d, centre, RADIUS)
    m = (np.where(on, t, 0.0)[..., None] * d - centre) / RADIUS
    n_dot_v = -np.einsum("...k,...k->...", d, m)[on]
    grid = np.linspace(max(n_dot_v.min() - 0.01, 0.01), 1.0, 16)
    ab = np.array([dfg_quadrature(float(x), rough, points=600) for x in grid])
    a = np.interp(n_dot_v, grid, ab[:, 0])[:, None]
    b = np.interp(n_dot_v, grid, ab[:, 1])[:, None]
    # Each lobe energy-compensated by 1 + F0 (1 / Ess - 1), Ess = A + B (Turquin 2019).
    ess = np.array([sum(dfg_quadrature(float(x), rough, points=600)) for x in grid])
    k = 1 / np.interp(n_dot_v, grid, ess)[:, None] - 1
    dielectric = (0.04 * a + b) * (1 + 0.04 * k)
    metal = (base * a + b) * (1 + base * k)
    diffuse = (1 - metallic) * base * (1 - dielectric)
    expected = SKY * (diffuse + (1 - metallic) * dielectric + metallic * metal)
    assert on.sum() > 100
    err = np.abs(faces[on] / expected - 1.0)
    # The diffuse part reads the irradiance volume (renderer/skylight/volume.py), whose
    # cells are about the sphere's size here: its grid points near the sphere see it dark
    # (5% at most); the shortcut above is 10 to 20 percent off.
    assert err.max() < 0.06, err.max()


def test_glTF_occlusion_texture_darkens_the_sky_light() -> None:
    """A quad facing the probe under a uniform sky, no lights, no ambient: an occlusion
    texture of 0 at strength s scales its sky light by 1 - s."""

    def centre(strength: float | None) -> np.ndarray:
        b = GltfBuilder()
        occ = None
        if strength is not None:
            img = np.zeros((2, 2, 4), np.uint8)
            img[..., 3] = 255
            occ = b.tex(b.add_texture(b.add_image(img)), strength=strength)
        mat = b.add_material(
            base_color=(0.8, 0.8, 0.8, 1), metallic=0.0, roughness=1.0, occlusion_texture=occ
        )
        pos, uv, idx = quad_arrays(2.0, 2.0)
        normals = np.tile([0.0, 0.0, 1.0], (4, 1)).astype(np.float32)
        prim = b.primitive(pos, idx, normals=normals, uv0=uv, material=mat)
        b.add_node(mesh=b.add_mesh([prim]), translation=(0.0, 0.0, -2.0), root=True)
        scenes = MemoryScenes()
        body = {
            "size": 16,
            "scene": {
                "gltf": scenes.add(b.glb()),
                "background": {"type": "color", "color": [SKY] * 3},
                "ambient": [0, 0, 0],
                "bounces": 0,
            },
        }
        req = {**body, "format": "ktx2", "pixel": "rgba16f", "mipmaps": False}
        data = render_request(validate_request(req), scenes).data
        (level,) = levels_from_output("ktx2", "", data)
        return level[5, 6:10, 6:10, :3].astype(np.float64)

    bare, half, full = centre(None), centre(0.5), centre(1.0)
    # Facing the probe, the quad sees the whole sky hemisphere in front of it.
    assert np.abs(bare / (0.8 * SKY) - 1.0).max() < 0.05
    assert np.abs(half / bare - 0.5).max() < 0.01
    assert full.max() < 1e-3
