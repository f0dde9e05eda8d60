"""The physical sky against Mitsuba's `sunsky` (sunsky.py), shared by
tests/lighting/test_mitsuba_sunsky.py and bench/sky_bench.py.

- `dome_error`: mean relative error (|ours - ref| summed over RGB over ref summed over
  RGB) over the texels above the horizon whose centre is more than 2 degrees from the
  sun's centre (the disc's radius is 0.27 degrees); checks that below the horizon both
  are 0.
- `sun_error`: a plane facing the sun lit by the sun alone (`sky_light: 0`, no ambient)
  against the noise-free direct reference with a directional light of Mitsuba's sun
  irradiance (its disc integrated by quadrature), as a mean relative error over lit
  texels off edges.
"""

from __future__ import annotations

import math

from tests.reference.compare import errors, relative, service
from tests.reference.render import direct, texel_directions
from tests.reference.sunsky import emitter, radiance, sun_irradiance, sun_vector

ELEVATIONS = (5.0, 30.0, 70.0)
TURBIDITIES = (2.5, 6.5)  # between the data's integer levels: the interpolation counts
AWAY_FROM_SUN = math.cos(math.radians(2.0))


def background(elevation: float, turbidity: float) -> dict:
    return {
        "type": "sky",
        "sun_elevation": elevation,
        "sun_azimuth": 35.0,
        "turbidity": turbidity,
        "albedo": [0.2, 0.3, 0.4],
    }


def probe(bg: dict, n: int, **scene: object) -> dict:
    return {
        "size": n,
        "seam": "none",
        "format": "ktx2",
        "pixel": "rgba16f",
        "scene": {"background": bg, "ambient": [0.0, 0.0, 0.0], **scene},
    }


def dome_error(elevation: float, turbidity: float, n: int) -> tuple[float, int]:
    """(mean relative error over the dome away from the sun, texels); also checks the
    lower hemisphere is 0 in both."""
    bg = background(elevation, turbidity)
    ours, _ = service(probe(bg, n))
    dirs = texel_directions(n)
    ref = radiance(emitter(bg), dirs)
    above = dirs[..., 1] > 0
    assert not ref[~above].any() and not ours[~above].any()
    dome = above & (dirs @ sun_vector(bg) < AWAY_FROM_SUN)
    return float(relative(ours, ref)[dome].mean()), int(dome.sum())


def sun_error(elevation: float, turbidity: float, n: int) -> float:
    """Relative error of the sun's light on a plane facing it (mean over lit texels)."""
    bg = background(elevation, turbidity)
    s = sun_vector(bg)
    plane = {
        "type": "plane",
        "center": (-2.0 * s).tolist(),
        "normal": s.tolist(),
        "size": [6.0, 6.0],
        "material": {"color": [0.8, 0.8, 0.8], "roughness": 0.7, "metallic": 0.0},
    }
    ours, _ = service(probe(bg, n, objects=[plane], sky_light=0.0, bounces=0))
    e = sun_irradiance(bg)
    sun = {"type": "directional", "direction": (-s).tolist(), "color": e.tolist(), "intensity": 1.0}
    ref_req = probe({"type": "color", "color": [0, 0, 0]}, n, objects=[plane], lights=[sun])
    ref = direct(ref_req, n)
    err = errors(ours, ref.rgb, ref.hit, ref.edge)
    assert err.texels > 100, "the plane must fill the view"
    return err.mre
