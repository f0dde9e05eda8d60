"""Issue 19: the `sky` background against Mitsuba 3's `sunsky` (tests/reference/sunsky.py),
at three sun elevations and two turbidities, both evaluated through texel centres (no
noise; the reference computed here, never stored).

- The dome: mean relative error (|ours - ref| summed over RGB over ref summed over RGB)
  within 3% over the texels above the horizon whose centre is more than 2 degrees from the
  sun's centre (the disc's radius is 0.27 degrees); below the horizon both are 0.
- The sun: a plane facing the sun, lit by the sun alone (`sky_light: 0`, no ambient),
  against the noise-free direct reference with a directional light of Mitsuba's sun
  irradiance (its disc integrated by quadrature): within 2%.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.reference.compare import service
from tests.reference.sky_compare import (
    ELEVATIONS,
    TURBIDITIES,
    background,
    dome_error,
    probe,
    sun_error,
)
from tests.reference.sunsky import emitter, radiance, sun_vector

N = 16
CASES = [(e, t) for e in ELEVATIONS for t in TURBIDITIES]


@pytest.mark.parametrize(("elevation", "turbidity"), CASES)
def test_sky_dome_matches_mitsuba_sunsky(elevation: float, turbidity: float) -> None:
    mre, texels = dome_error(elevation, turbidity, N)
    print(f"elevation {elevation} turbidity {turbidity}: {100 * mre:.3f}% over {texels}")
    assert texels > 600
    assert mre <= 0.03, f"mean relative error {100 * mre:.2f}% over the dome"


@pytest.mark.parametrize(("elevation", "turbidity"), CASES)
def test_sun_irradiance_matches_mitsuba_sunsky(elevation: float, turbidity: float) -> None:
    mre = sun_error(elevation, turbidity, N)
    print(f"elevation {elevation} turbidity {turbidity}: sun {100 * mre:.3f}%")
    assert mre <= 0.02, f"sun irradiance off by {100 * mre:.2f}%"


def test_sun_is_the_shadow_casting_directional_light() -> None:
    """A box between the plane and the sun shades it: the sun casts shadows, from the
    sky's sun direction."""
    bg = background(30.0, 3.0)
    s = sun_vector(bg)
    floor = {"type": "plane", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [20, 20]}
    caster = {
        "type": "box",
        "center": (np.array([0, -1, 0]) + 0.6 * s).tolist(),
        "size": [0.5, 0.5, 0.5],
    }
    lit, _ = service(probe(bg, N, objects=[floor], sky_light=0.0, bounces=0))
    shaded, _ = service(probe(bg, N, objects=[floor, caster], sky_light=0.0, bounces=0))
    down = 3  # the -Y face: the floor under the probe, where the box's shadow falls
    centre = shaded[down, N // 2 - 1 : N // 2 + 1, N // 2 - 1 : N // 2 + 1]
    assert lit[down, N // 2, N // 2].sum() > 0.05
    assert centre.max() == 0.0, "the floor under the box must be in the sun's shadow"


def test_sun_disc_radiance_matches_mitsuba_sunsky() -> None:
    """The sun at the zenith, seen by the centre texel of the +Y face of an odd-sized probe:
    the disc adds Mitsuba's sun radiance there (within 2%)."""
    n = 15
    bg = {**background(90.0, 3.0), "sun_azimuth": 0.0}
    req = probe(bg, n)
    with_disc, _ = service(req)
    without, _ = service(
        {**req, "scene": {**req["scene"], "background": {**bg, "sun_disc": False}}}
    )
    ours = (with_disc - without)[2, n // 2, n // 2]
    ref = radiance(emitter(bg, sky=False), np.array([[0.0, 1.0, 0.0]]))[0]
    assert ref.min() > 0
    assert np.abs(ours / ref - 1).max() <= 0.02, (ours, ref)
    off_disc = np.ones((6, n, n), bool)
    off_disc[2, n // 2, n // 2] = False
    assert np.array_equal(with_disc[off_disc], without[off_disc])


def test_sky_lights_surfaces_without_the_disc() -> None:
    """The physical sky reaches surfaces through the sky-light chain, and its environment
    leaves the disc out (the sun's light is the directional light's): a scene lit by sky
    and sun gives the same surface texels with and without the disc. The sun lies on a
    texel centre of the environment's +Y face (ENV_SIZE 32, seam 'none'), where a disc
    drawn into it would be seen."""
    centre = 1 / 32  # texel 16's centre: 2 * 16.5 / 32 - 1
    bg = {
        **background(math.degrees(math.atan2(1.0, math.hypot(centre, centre))), 3.0),
        "sun_azimuth": 135.0,  # towards (+x, +z): (centre, 1, centre) normalised
    }
    floor = {"type": "plane", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [20, 20]}
    sky_lit, _ = service(probe({**bg, "sun": False}, N, objects=[floor], bounces=0))
    assert sky_lit[3].min() > 0.005, "the floor is lit by the sky alone"
    scene = {"objects": [floor], "bounces": 0}  # bounces >= 1 share bounce_request's copy
    a, _ = service(probe(bg, N, **scene))
    b, _ = service(probe({**bg, "sun_disc": False}, N, **scene))
    assert np.array_equal(a[3], b[3]), "the floor must not see the disc through the sky light"


@pytest.mark.parametrize(
    "bg",
    [
        {"type": "sky", "sun_elevation": 0.0, "turbidity": 1.0},  # fit < 0 in blue
        {"type": "sky", "sun_elevation": 90.0, "turbidity": 10.0, "albedo": [1, 1, 1]},
        {"type": "sky", "intensity": 1e5},  # the sun past a request light's bound
    ],
    ids=["horizon-clear", "zenith-hazy", "bright"],
)
def test_extreme_skies_render(bg: dict) -> None:
    floor = {"type": "plane", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [20, 20]}
    ours, _ = service(probe(bg, 8, objects=[floor]))
    assert np.isfinite(ours).all() and ours.min() >= 0.0
