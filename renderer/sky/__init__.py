"""The physical sky: Hosek-Wilkie 2012 (RGB) with the sun (hosek.py: the model's set-up in numpy;
physical.py: a `sky` background's sun direction, sun light and shader uniforms)."""

from .hosek import SUN_HALF_APERTURE, SUN_SOLID_ANGLE, SkyState
from .physical import sky_state, sun_direction, sun_irradiance, sun_light, uniforms

__all__ = [
    "SUN_HALF_APERTURE",
    "SUN_SOLID_ANGLE",
    "SkyState",
    "sky_state",
    "sun_direction",
    "sun_irradiance",
    "sun_light",
    "uniforms",
]
