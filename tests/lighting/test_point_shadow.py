"""Issue 10, shadows: a point light (and a spot light) in a closed box room with a sphere
between it and the floor. Floor texels inside the analytic shadow (the segment from the
floor point to the light crosses the sphere) read the unlit value, the others the lit value
of the same probe without shadows, but within 2 texels of the shadow's edge. The light's
cube map is looked up across all six of its faces: the probe sees floor under several."""

from __future__ import annotations

import numpy as np
import pytest

from tests.lighting.geometry import (
    hit_plane_y,
    hit_sphere,
    segment_hits_sphere,
    srgb8,
    stable_classes,
    texel_directions,
)
from tests.lighting.probe import rgb

EYE = np.array([2.5, 1.8, 2.0])
LIGHT = np.array([-0.6, 3.2, 0.4])
CENTRE, RADIUS = np.array([-0.3, 1.6, 0.2]), 0.6
HALF = 4.0  # the room: |x|, |z| < 4, 0 < y < 4
AMBIENT, ALBEDO = 0.05, 0.8


def light(kind: str, shadows: bool) -> dict:
    out = {"type": kind, "position": LIGHT.tolist(), "intensity": 8.0, "shadows": shadows}
    if kind == "spot":  # a perspective shadow map: the cone covers the sphere's shadow
        out.update(direction=[0.1, -1.0, 0.05], outer_cone_angle=1.1, inner_cone_angle=0.9)
    return out


def request(n: int, samples: int, shadows: bool, kind: str = "point") -> dict:
    return {
        "size": n,
        "samples": samples,
        "layout": "faces",
        "position": EYE.tolist(),
        "scene": {
            "background": {"type": "color", "color": [1, 1, 1]},
            "ambient": [AMBIENT] * 3,
            "bounces": 0,  # direct light only: no light reflected off the other surfaces
            "lights": [light(kind, shadows)],
            "objects": [
                {
                    "type": "box",
                    "center": [0, HALF / 2, 0],
                    "size": [2 * HALF, HALF, 2 * HALF],
                    "material": {"color": [ALBEDO] * 3, "roughness": 1.0},
                },
                {
                    "type": "sphere",
                    "center": CENTRE.tolist(),
                    "radius": RADIUS,
                    "segments": [128, 64],
                },
            ],
        },
    }


def classify(n: int, offset: tuple[float, float]) -> np.ndarray:
    """0 not the floor, 1 floor the light reaches, 2 floor in the sphere's shadow."""
    d = texel_directions(n, offset)
    t_floor, p = hit_plane_y(EYE, d, 0.0, HALF)
    on_floor = np.isfinite(t_floor) & (t_floor < hit_sphere(EYE, d, CENTRE, RADIUS))
    shadowed = segment_hits_sphere(p, np.broadcast_to(LIGHT, p.shape), CENTRE, RADIUS)
    return np.where(on_floor, np.where(shadowed, 2, 1), 0)


@pytest.mark.parametrize(
    ("n", "samples", "kind"), [(64, 1, "point"), (128, 4, "point"), (64, 1, "spot")]
)
def test_floor_in_the_light_s_shadow_reads_ambient(n: int, samples: int, kind: str) -> None:
    lit = rgb(request(n, samples, False, kind))
    shadowed = rgb(request(n, samples, True, kind))
    cls = stable_classes(classify, n)
    inside, outside = cls == 2, cls == 1
    assert inside.sum() > 40 and outside.sum() > 200
    unlit = srgb8(AMBIENT * ALBEDO)
    assert np.abs(shadowed[inside] - unlit).max() <= 1
    assert np.abs(lit[inside] - unlit).min() > 20
    assert np.abs(shadowed[outside] - lit[outside]).max() <= 1
    # The walls and ceiling (not the floor) are lit alike: nothing shadows them.
    walls = cls == 0
    assert np.mean(np.abs(shadowed[walls] - lit[walls]) <= 1) > 0.9


@pytest.mark.parametrize("kind", ["point", "spot"])
def test_a_light_outside_the_room_does_not_reach_in(kind: str) -> None:
    """The room's walls lie on the scene's bounds. A light inside needs none of them in its
    map (they shadow nothing); one outside must keep the wall it shines on: the room then
    reads as it does without the light."""
    outside = request(32, 1, True, kind)
    src = outside["scene"]["lights"][0]
    src["position"] = [HALF + 2.0, 2.0, 0.5]
    if kind == "spot":
        src["direction"] = [-1.0, -0.1, 0.0]
    dark = request(32, 1, True, kind)
    dark["scene"]["lights"] = []
    without = request(32, 1, False, kind)
    without["scene"]["lights"] = [{**src, "shadows": False}]
    assert np.abs(rgb(without) - rgb(dark)).max() > 20  # unshadowed, it shines through
    assert np.abs(rgb(outside) - rgb(dark)).max() <= 1
