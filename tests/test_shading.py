"""The shading model and geometry kinds against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from renderer.render.face_render import render_levels
from renderer.validate import validate_request
from tests.analytic import srgb8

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
    """glTF BRDF * cos for N = V = L: F = F0 = 0.04, D = 1/(pi a^2), V = 1/(4 a)."""
    a = roughness**2
    f0 = 0.04
    d = 1.0 / (math.pi * a * a)
    vis = 0.5 / (2.0 * a)
    return (1 - f0) * albedo / math.pi + f0 * d * vis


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
