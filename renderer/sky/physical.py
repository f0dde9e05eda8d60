"""A `sky` background as the renderer uses it: the sun's direction, the sky's model
parameters and the sun as a directional light (the one sun: its shadows are the
directional light's, renderer/render/shadows.py)."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..request import DirectionalLight, SkyBackground
from . import hosek


def sun_direction(bg: SkyBackground) -> tuple[float, float, float]:
    """Unit vector towards the sun: azimuth from -Z towards +X, elevation above y = 0."""
    el, az = math.radians(bg.sun_elevation), math.radians(bg.sun_azimuth)
    return (math.cos(el) * math.sin(az), math.sin(el), -math.cos(el) * math.cos(az))


@lru_cache(maxsize=64)
def _state(elevation: float, turbidity: float, albedo: tuple[float, ...]) -> hosek.SkyState:
    return hosek.sky_state(math.radians(elevation), turbidity, (albedo[0], albedo[1], albedo[2]))


@lru_cache(maxsize=64)
def _sun(elevation: float, turbidity: float) -> tuple[float, float, float]:
    # The solar fit dips below 0 in blue for a clear sun on the horizon: no light there.
    e = np.maximum(hosek.sun_irradiance(math.radians(elevation), turbidity), 0.0)
    return (float(e[0]), float(e[1]), float(e[2]))


def sky_state(bg: SkyBackground) -> hosek.SkyState:
    return _state(bg.sun_elevation, bg.turbidity, tuple(bg.albedo))


def sun_irradiance(bg: SkyBackground) -> tuple[float, float, float]:
    """RGB irradiance of the sun on a plane facing it (0 without `sun`)."""
    if not bg.sun:
        return (0.0, 0.0, 0.0)
    e = _sun(bg.sun_elevation, bg.turbidity)
    return (e[0] * bg.intensity, e[1] * bg.intensity, e[2] * bg.intensity)


def sun_light(bg: SkyBackground) -> list[DirectionalLight]:
    """The sun as the scene's directional light (none without `sun` or at intensity 0)."""
    e = sun_irradiance(bg)
    peak = max(e)
    if peak <= 0.0:
        return []
    x, y, z = sun_direction(bg)
    travel = (-x, -y, -z)
    colour = (e[0] / peak, e[1] / peak, e[2] / peak)
    # Built from validated fields, not validated again: `intensity` may scale the sun past
    # a request light's bound (MAX_RADIANCE), which is a bound on what users write.
    return [
        DirectionalLight.model_construct(
            type="directional", direction=travel, color=colour, intensity=peak, shadows=True
        )
    ]


def uniforms(bg: SkyBackground) -> dict[str, object]:
    """The sky shader's uniforms (shaders.sky_fs('sky')). The sun's disc has the
    uniform radiance that gives the sun's irradiance over its solid angle."""
    state = sky_state(bg)
    e = sun_irradiance(bg) if bg.sun_disc else (0.0, 0.0, 0.0)
    disc_radiance = tuple(c / hosek.SUN_SOLID_ANGLE for c in e)
    return {
        "u_hw": np.ascontiguousarray(state.params.T, dtype="f4"),  # (9, 3): vec3 u_hw[9]
        "u_hw_rad": tuple(float(c) * bg.intensity for c in state.radiance),
        "u_sun": sun_direction(bg),
        "u_sun_cos": math.cos(hosek.SUN_HALF_APERTURE),
        "u_sun_radiance": disc_radiance,
    }
