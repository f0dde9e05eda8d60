"""A `sky` background as the renderer uses it: the sun's direction, the sky's model
parameters and the sun as a directional light (the one sun: its shadows are the
directional light's, renderer/render/shadows.py)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from ..request import DirectionalLight, SkyBackground
from . import hosek


def named_sun(bg: SkyBackground, lights: Sequence[Any]) -> DirectionalLight | None:
    """The directional light `sun_light` names (validated to exist: renderer/validate.py)."""
    if bg.sun_light is None:
        return None
    for light in lights:
        if isinstance(light, DirectionalLight) and light.name == bg.sun_light:
            return light
    raise ValueError(f"no directional light named {bg.sun_light!r}")


def sun_angles(bg: SkyBackground, lights: Sequence[Any] = ()) -> tuple[float, float]:
    """(elevation, azimuth) in degrees from whichever way the request gives the sun."""
    light = named_sun(bg, lights)
    travel = light.direction if light is not None else bg.sun_direction
    if travel is None:
        return (45.0 if bg.sun_elevation is None else bg.sun_elevation, bg.sun_azimuth or 0.0)
    x, y, z = (-c for c in travel)
    elevation = math.degrees(math.asin(max(0.0, min(1.0, y))))
    return elevation, math.degrees(math.atan2(x, -z))


def sun_direction(bg: SkyBackground, lights: Sequence[Any] = ()) -> tuple[float, float, float]:
    """Unit vector towards the sun: azimuth from -Z towards +X, elevation above y = 0."""
    elevation, azimuth = sun_angles(bg, lights)
    el, az = math.radians(elevation), math.radians(azimuth)
    return (math.cos(el) * math.sin(az), math.sin(el), -math.cos(el) * math.cos(az))


@lru_cache(maxsize=64)
def _state(elevation: float, turbidity: float, albedo: tuple[float, ...]) -> hosek.SkyState:
    return hosek.sky_state(math.radians(elevation), turbidity, (albedo[0], albedo[1], albedo[2]))


@lru_cache(maxsize=64)
def _sun(elevation: float, turbidity: float) -> tuple[float, float, float]:
    # The solar fit dips below 0 in blue for a clear sun on the horizon: no light there.
    e = np.maximum(hosek.sun_irradiance(math.radians(elevation), turbidity), 0.0)
    return (float(e[0]), float(e[1]), float(e[2]))


def sky_state(bg: SkyBackground, lights: Sequence[Any] = ()) -> hosek.SkyState:
    return _state(sun_angles(bg, lights)[0], bg.turbidity, tuple(bg.albedo))


def sun_irradiance(bg: SkyBackground, lights: Sequence[Any] = ()) -> tuple[float, float, float]:
    """RGB irradiance of the sun on a plane facing it (0 without `sun`)."""
    if not bg.sun:
        return (0.0, 0.0, 0.0)
    e = _sun(sun_angles(bg, lights)[0], bg.turbidity)
    return (e[0] * bg.intensity, e[1] * bg.intensity, e[2] * bg.intensity)


def sun_light(bg: SkyBackground) -> list[DirectionalLight]:
    """The sun as the scene's directional light (none without `sun`, at intensity 0, or
    with `sun_light`: then the named light is the sun)."""
    if bg.sun_light is not None:
        return []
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


def uniforms(bg: SkyBackground, lights: Sequence[Any] = ()) -> dict[str, object]:
    """The sky shader's uniforms (shaders.sky_fs('sky')). The sun's disc has the
    uniform radiance that gives the sun's irradiance over its solid angle."""
    state = sky_state(bg, lights)
    e = sun_irradiance(bg, lights) if bg.sun_disc else (0.0, 0.0, 0.0)
    disc_radiance = tuple(c / hosek.SUN_SOLID_ANGLE for c in e)
    return {
        "u_hw": np.ascontiguousarray(state.params.T, dtype="f4"),  # (9, 3): vec3 u_hw[9]
        "u_hw_rad": tuple(float(c) * bg.intensity for c in state.radiance),
        "u_sun": sun_direction(bg, lights),
        "u_sun_cos": math.cos(hosek.SUN_HALF_APERTURE),
        "u_sun_radiance": disc_radiance,
    }
