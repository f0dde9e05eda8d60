"""The shading model and geometry kinds against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from renderer.render.face_render import render_levels
from renderer.validate import validate_request
from tests.analytic import srgb8
from tests.lighting.geometry import texel_directions

PX, NX, PY, NY, PZ, NZ = range(6)
BLACK_SKY = {"type": "color", "color": [0, 0, 0]}
GREY = {"color": [0.5, 0.5, 0.5], "roughness": 1.0, "metallic": 0.0}


def centre(level: np.ndarray, face: int) -> np.ndarray:
    n = level.shape[1]
    return level[face, n // 2, n // 2, :3].astype(np.float64)


def ground_request(light: dict, **scene: object) -> dict:
    return {
        "size": 33,
        "format": "ktx2",
        "pixel": "rgba16f",
        "scene": {
            "background": BLACK_SKY,
            "ambient": [0, 0, 0],
            "bounces": 0,  # the lights alone (a bounce off the plane would add SH9 ringing)
            "lights": [light],
            "objects": [
                {"type": "plane", "center": [0, -1, 0], "size": [50, 50], "material": GREY}
            ],
            **scene,
        },
    }


def brdf_head_on(albedo: float, roughness: float) -> float:
    """glTF BRDF * cos for N = V = L: F = F0 = 0.04, D = 1/(pi a^2), V = 1/(4 a), the lobe
    times its energy compensation 1 + F0 (1 / Ess - 1) (Ess at the DFG table's last texel)."""
    a = roughness**2
    f0 = 0.04
    d = 1.0 / (math.pi * a * a)
    vis = 0.5 / (2.0 * a)
    edge = 63.5 / 64
    ess = float(single_scatter_albedo(np.array(edge), min(roughness, edge)))
    return (1 - f0) * albedo / math.pi + f0 * d * vis * (1 + f0 * (1 / ess - 1))


def _ggx(
    n: np.ndarray, v: np.ndarray, to_l: np.ndarray, rough: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n.l, v.h, D * Vis): GGX with the height-correlated Smith visibility (the glTF
    Sample Viewer's), alpha = roughness^2."""
    h = (v + to_l) / np.linalg.norm(v + to_l, axis=-1, keepdims=True)
    dot = lambda a, b: np.sum(a * b, axis=-1, keepdims=True)  # noqa: E731
    nl, nv, nh, vh = (np.clip(dot(*p), 0, 1) for p in ((n, to_l), (n, v), (n, h), (v, h)))
    a2 = rough**4
    d = a2 / (math.pi * (nh * nh * (a2 - 1) + 1) ** 2)
    vis = 0.5 / (nl * np.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nl * nl * (1 - a2) + a2))
    return nl, vh, d * vis


def gltf_spec_brdf(
    n: np.ndarray,
    v: np.ndarray,
    to_l: np.ndarray,
    base: np.ndarray,
    metallic: float,
    rough: float,
    compensate: bool = True,
) -> np.ndarray:
    """f * (n.l), (..., 3), the glTF 2.0 spec's complete model (Appendix B), written from it:
    material = mix(dielectric_brdf, metal_brdf, metallic), metal = conductor_fresnel(base,
    specular), dielectric = fresnel_mix(ior 1.5, base / pi, specular), Schlick on v.h. With
    `compensate`, each lobe's specular times its multiple-scattering energy compensation
    1 + F0 (1 / Ess - 1) (Turquin 2019; F0 0.04 for the dielectric, base for the metal)."""
    nl, vh, specular = _ggx(n, v, to_l, rough)
    schlick = (1 - vh) ** 5
    f0 = ((1 - 1.5) / (1 + 1.5)) ** 2  # 0.04
    # Ess as the service's 64 x 64 DFG table holds it: at texel centres, so n.v and the
    # roughness stop half a texel short of 0 and 1 (roughness 1 reads 0.992's Ess, 2% above).
    edge = (0.5 / 64, 63.5 / 64)
    n_dot_v = np.clip(np.sum(n * v, axis=-1), *edge)
    k = 1 / single_scatter_albedo(n_dot_v, float(np.clip(rough, *edge)))[..., None] - 1
    k = k if compensate else 0 * k
    metal = specular * (1 + base * k) * (base + (1 - base) * schlick)
    fr = f0 + (1 - f0) * schlick
    dielectric = (1 - fr) * base / math.pi + fr * specular * (1 + f0 * k)
    return ((1 - metallic) * dielectric + metallic * metal) * nl


def single_scatter_albedo(n_dot_v: np.ndarray, rough: float) -> np.ndarray:
    """Ess = A + B: the GGX lobe's directional albedo at F0 = 1, by the quadrature of
    tests/ibl/test_brdf_lut.py (interpolated over n.v)."""
    from tests.ibl.test_brdf_lut import dfg_quadrature

    grid = np.linspace(0.0, 1.0, 41) ** 1.5  # denser at grazing
    grid = grid * (grid.max() - 0.005) + 0.005
    ess = np.array([sum(dfg_quadrature(float(x), rough, points=600)) for x in grid])
    return np.asarray(np.interp(n_dot_v, grid, ess))


def blended_f0_brdf(
    n: np.ndarray, v: np.ndarray, to_l: np.ndarray, base: np.ndarray, metallic: float, rough: float
) -> np.ndarray:
    """The shortcut the service drew before: F = F(mix(0.04, base, m)) over the diffuse too,
    (1 - F) (1 - m) base / pi + F D Vis, no energy compensation."""
    nl, vh, specular = _ggx(n, v, to_l, rough)
    f0 = 0.04 + (base - 0.04) * metallic
    f = f0 + (1 - f0) * (1 - vh) ** 5
    return ((1 - f) * (1 - metallic) * base / math.pi + f * specular) * nl


BASE = (0.9, 0.6, 0.3)


@pytest.mark.parametrize(("metallic", "roughness"), [(0.5, 0.3), (0.5, 0.8), (1.0, 1.0)])
def test_partly_metallic_plane_is_the_spec_complete_model(
    metallic: float, roughness: float
) -> None:
    """A plane of base (0.9, 0.6, 0.3) under a directional light, seen at every angle from
    straight down to grazing; texel by texel the numpy model above. `pytest -s` prints the
    8-bit steps per view angle from it: of the render, of the blended-F0 shortcut without
    compensation (what the service drew before) and of the model without compensation."""
    base = np.asarray(BASE)
    to_light = np.array([0.5, 1.0, 0.3]) / np.linalg.norm([0.5, 1.0, 0.3])
    light = {"type": "directional", "direction": (-to_light).tolist(), "intensity": 2.0}
    body = ground_request(light)
    material = {"color": list(BASE), "roughness": roughness, "metallic": metallic}
    body["scene"]["objects"][0]["material"] = material
    body["scene"]["sky_light"] = 0.0
    body["size"] = 65
    (level,) = render_levels(validate_request(body))
    d = texel_directions(65)
    t = -1.0 / np.minimum(d[..., 1], -1e-9)
    hit = (d[..., 1] < -0.1) & (np.abs(t * d[..., 0]) < 20) & (np.abs(t * d[..., 2]) < 20)
    n = np.broadcast_to([0.0, 1.0, 0.0], d.shape)
    args = (n, -d, np.broadcast_to(to_light, d.shape), base, metallic, roughness)
    want = 2.0 * gltf_spec_brdf(*args)
    got = level[..., :3].astype(np.float64)
    angle = np.degrees(np.arccos(-d[..., 1]))  # from the plane's normal
    others = {
        "blended-F0 shortcut (before)": 2.0 * blended_f0_brdf(*args),
        "no energy compensation": 2.0 * gltf_spec_brdf(*args, compensate=False),
    }
    for lo in range(0, 90, 15):
        band = hit & (angle >= lo) & (angle < lo + 15)
        if band.any():
            steps = np.abs(srgb8(got[band]) - srgb8(want[band]))
            line = f"metallic {metallic} roughness {roughness} view {lo:2d}-{lo + 15:2d} deg, "
            line += f"8-bit steps from the reference: rendered max {steps.max()} mean "
            line += f"{steps.mean():.2f}"
            for what, other in others.items():
                off = np.abs(srgb8(other[band]) - srgb8(want[band]))
                line += f"; {what} max {off.max()} mean {off.mean():.2f}"
            print(line)
    assert hit.sum() > 3000
    np.testing.assert_allclose(got[hit], want[hit], rtol=4e-3, atol=2e-3)
    # Not vacuous: the shortcut is far off on partly metallic materials, the lobe without
    # compensation on rough ones.
    if metallic < 1:
        assert np.abs(others["blended-F0 shortcut (before)"] - want)[hit].max() > 0.03
    if roughness > 0.5:
        assert np.abs(others["no energy compensation"] - want)[hit].max() > 0.03


def test_directional_light_on_a_ground_plane() -> None:
    (level,) = render_levels(
        validate_request(
            ground_request({"type": "directional", "direction": [0, -1, 0], "intensity": math.pi})
        )
    )
    expected = brdf_head_on(0.5, 1.0) * math.pi  # = 0.49
    np.testing.assert_allclose(centre(level, NY), expected, atol=2e-3)
    assert centre(level, PY).max() == 0  # nothing above


@pytest.mark.parametrize("light_range", [None, 2.0])
def test_point_light_falls_off(light_range: float | None) -> None:
    light = {"type": "point", "position": [0, -0.5, 0], "intensity": 1.0, "range": light_range}
    (level,) = render_levels(validate_request(ground_request(light)))
    d = 0.5
    window = 1.0 if light_range is None else (1 - (d / light_range) ** 4) ** 2
    expected = brdf_head_on(0.5, 1.0) * window / d**2
    np.testing.assert_allclose(centre(level, NY), expected, rtol=2e-3)


def test_ambient_exposure_and_emissive_in_rgba8() -> None:
    req = validate_request(
        {
            "size": 9,
            "exposure": 0.5,
            "scene": {
                "background": {"type": "color", "color": [0.2, 0.4, 0.8]},
                "ambient": [0.5, 0.5, 0.5],
                "sky_light": 0.0,  # ambient and emissive alone (sky light: tests/lighting)
                "objects": [
                    {
                        "type": "sphere",
                        "center": [0, 0, -4],
                        "radius": 2,
                        "material": {"color": [0.6, 0.2, 0.0], "emissive": [0.0, 0.0, 0.4]},
                    },
                    {
                        "type": "sphere",
                        "center": [0, 0, 4],
                        "radius": 2,
                        "material": {"color": [0, 0, 0], "emissive": [1, 0, 0]},
                    },
                ],
            },
        }
    )
    (level,) = render_levels(req)
    np.testing.assert_array_equal(
        centre(level, NZ), srgb8(0.5 * (np.array([0.3, 0.1, 0.0]) + [0, 0, 0.4]))
    )
    np.testing.assert_array_equal(centre(level, PX), srgb8(0.5 * np.array([0.2, 0.4, 0.8])))
    req_exact = validate_request(
        {
            "size": 9,
            "scene": {
                "background": BLACK_SKY,
                "ambient": [0, 0, 0],
                "objects": [
                    {
                        "type": "sphere",
                        "center": [0, 0, 4],
                        "radius": 2,
                        "material": {"color": [0, 0, 0], "emissive": [1, 0, 0]},
                    }
                ],
            },
        }
    )
    (level,) = render_levels(req_exact)
    assert tuple(level[PZ, 4, 4]) == (255, 0, 0, 255)


def emissive(colour: list[float]) -> dict:
    return {"color": [0, 0, 0], "emissive": colour}


def test_object_kinds_land_where_they_should() -> None:
    box = {
        "type": "box",
        "center": [4, 0, 0],
        "size": [1, 6, 6],
        "rotation": [0, math.sin(math.pi / 8), 0, math.cos(math.pi / 8)],
        "material": emissive([1, 0, 0]),
    }
    plane = {
        "type": "plane",
        "center": [0, 0, 5],
        "normal": [0, 0, -1],
        "size": [2, 0.5],
        "material": emissive([0, 1, 0]),
    }
    tri = {
        "type": "mesh",
        "positions": [[-3, 3, -1], [3, 3, -1], [0, 3, 3]],
        "indices": [[0, 1, 2]],
        "material": emissive([0, 0, 1]),
    }
    req = validate_request(
        {
            "size": 64,
            "scene": {
                "background": BLACK_SKY,
                "ambient": [0, 0, 0],
                "sky_light": 0.0,  # no reflections of one emitter in another
                "objects": [box, plane, tri],
            },
        }
    )
    (level,) = render_levels(req)
    assert tuple(centre(level, PX)) == (255, 0, 0)
    assert tuple(centre(level, PZ)) == (0, 255, 0)
    assert tuple(centre(level, PY)) == (0, 0, 255)
    # width runs along u = normalize(Y x n) = X, height along v = n x u = Y
    pz = level[PZ, :, :, 1] > 128
    rows, cols = np.nonzero(pz)
    assert (cols.max() - cols.min()) > 3 * (rows.max() - rows.min())
    assert centre(level, NY).max() == 0  # nothing straight below the probe
