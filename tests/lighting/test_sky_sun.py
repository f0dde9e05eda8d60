"""Issue 19: a `sky` background's sun given three ways (angles, `sun_direction`, or
`sun_light` naming a directional light of the scene) gives the same probe, and a named
light is the sun itself, not doubled. The 422s are in tests/test_validation.py."""

from __future__ import annotations

import math

import numpy as np

from renderer import sky
from renderer.render.lights import scene_lights
from renderer.validate import validate_request
from tests.reference.compare import service

N = 16
ELEVATION, AZIMUTH = 30.0, 35.0
FLOOR = {"type": "plane", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [20, 20]}
BOX = {"type": "box", "center": [0.5, -0.5, -0.6], "size": [0.5, 0.5, 0.5]}
SKY = {"type": "sky", "turbidity": 3.0}


def _travel() -> list[float]:
    """The way the sunlight travels: minus the unit vector towards the sun (azimuth from
    -Z towards +X, elevation above y = 0), written out here rather than taken from the code."""
    el, az = math.radians(ELEVATION), math.radians(AZIMUTH)
    return [-math.cos(el) * math.sin(az), -math.sin(el), math.cos(el) * math.cos(az)]


def _request(background: dict, lights: list[dict] | None = None) -> dict:
    return {
        "size": N,
        "format": "ktx2",
        "pixel": "rgba16f",
        "scene": {"background": background, "objects": [FLOOR, BOX], "lights": lights or []},
    }


def _named_sun() -> dict:
    """A directional light with the sky's own sun irradiance (its colour and intensity as the
    angles give them) and the same direction, named for `sun_light`."""
    angles = validate_request(_request({**SKY, "sun_elevation": ELEVATION, "sun_azimuth": AZIMUTH}))
    (own,) = sky.sun_light(angles.scene.background)
    return {
        "type": "directional",
        "name": "sun",
        "direction": _travel(),
        "color": list(own.color),
        "intensity": own.intensity,
    }


def test_three_ways_give_the_same_probe() -> None:
    by_angles, _ = service(_request({**SKY, "sun_elevation": ELEVATION, "sun_azimuth": AZIMUTH}))
    by_direction, _ = service(_request({**SKY, "sun_direction": _travel()}))
    by_light, _ = service(_request({**SKY, "sun_light": "sun"}, [_named_sun()]))
    assert by_angles[3].max() > 0.05, "the floor is sunlit"
    assert by_angles[3].min() < 0.5 * by_angles[3].max(), "the box shades the floor"
    np.testing.assert_allclose(by_direction, by_angles, rtol=1e-3, atol=1e-5)
    np.testing.assert_allclose(by_light, by_angles, rtol=1e-3, atol=1e-5)


def test_named_light_is_the_sun_not_doubled() -> None:
    req = validate_request(_request({**SKY, "sun_light": "sun"}, [_named_sun()]))
    lights = scene_lights(req.scene.lights, background=req.scene.background)
    assert lights == list(req.scene.lights), "no second sun light is added"
    # The named light off leaves the floor lit as by the sky without a sun: no hidden
    # second sun light adds to it.
    off = _request({**SKY, "sun_light": "sun"}, [{**_named_sun(), "intensity": 0.0}])
    sunless = _request({**SKY, "sun_elevation": ELEVATION, "sun_azimuth": AZIMUTH, "sun": False})
    dark, _ = service(off)
    sky_only, _ = service(sunless)
    lit, _ = service(req.model_dump())
    assert lit[3].max() > 1.5 * dark[3].max(), "the named light lights the floor"
    np.testing.assert_allclose(dark[3], sky_only[3], rtol=1e-3, atol=1e-5)
