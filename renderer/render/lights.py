"""The lights one render uses and their uniforms.

A glTF file's KHR_lights_punctual lights become request lights one to one: the request's
`intensity` is in the file's units (lux for directional, candela for point and spot), since
the shaders already treat a directional intensity as illuminance at normal incidence and a
point or spot intensity as luminous intensity falling off as 1/d^2. So a light in the file
and the same light written in the request are the same model and give the same bytes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import moderngl
import numpy as np
from pydantic import TypeAdapter, ValidationError

from .. import sky
from ..gltf.model import GltfError, LightData
from ..request import (
    Background,
    DirectionalLight,
    Light,
    PointLight,
    SkyBackground,
    SpotLight,
)

_LIGHT = TypeAdapter(Light)


def request_light(
    light: LightData, index: int = 0, shadows: bool = True
) -> DirectionalLight | PointLight | SpotLight:
    """The request light that renders exactly like this file light."""
    data: dict[str, Any] = {
        "type": light.type,
        "shadows": shadows,
        "color": [float(c) for c in light.color],
        "intensity": float(light.intensity),
    }
    if light.type != "directional":
        data["position"] = [float(c) for c in light.position]
        data["range"] = None if light.range is None else float(light.range)
    if light.type != "point":
        data["direction"] = [float(c) for c in light.direction]
    if light.type == "spot":
        data["inner_cone_angle"] = float(light.inner_cone_angle)
        data["outer_cone_angle"] = float(light.outer_cone_angle)
    try:
        return cast(DirectionalLight | PointLight | SpotLight, _LIGHT.validate_python(data))
    except ValidationError as exc:  # the importer validates; this is a last guard
        raise GltfError(f"lights[{index}]", str(exc.errors()[0]["msg"])) from exc


def scene_lights(
    own: Sequence[Any],
    from_file: Sequence[LightData] = (),
    shadows: bool = True,
    background: Background | None = None,
) -> list[DirectionalLight | PointLight | SpotLight]:
    """The file's lights first (casting shadows when `shadows`, GltfRef.shadows), then the
    request's own (which add to the file), then a physical sky's sun."""
    from_file_lights = [request_light(light, i, shadows) for i, light in enumerate(from_file)]
    sun = sky.sun_light(background) if isinstance(background, SkyBackground) else []
    return from_file_lights + list(own) + sun


def split(
    lights: Sequence[Any],
) -> tuple[list[DirectionalLight], list[PointLight], list[SpotLight]]:
    return (
        [light for light in lights if isinstance(light, DirectionalLight)],
        [light for light in lights if isinstance(light, PointLight)],
        [light for light in lights if isinstance(light, SpotLight)],
    )


def counts(lights: Sequence[Any]) -> tuple[int, int, int]:
    d, p, s = split(lights)
    return len(d), len(p), len(s)


def _write(prog: moderngl.Program, name: str, values: list) -> None:
    if values and name in prog:
        cast(moderngl.Uniform, prog[name]).write(np.asarray(values, dtype="f4").tobytes())


def _inv_range2(light: PointLight | SpotLight) -> float:
    return 1.0 / light.range**2 if light.range else 0.0


def write_uniforms(prog: moderngl.Program, lights: Sequence[Any]) -> None:
    """Every light uniform of a program made by `shaders.light_code(*counts(lights))`."""
    directional, points, spots = split(lights)
    _write(prog, "u_dir_to_light", [[-c for c in light.direction] for light in directional])
    _write(
        prog,
        "u_dir_radiance",
        [[c * light.intensity for c in light.color] for light in directional],
    )
    _write(prog, "u_point_pos", [[*light.position, _inv_range2(light)] for light in points])
    _write(
        prog, "u_point_radiance", [[c * light.intensity for c in light.color] for light in points]
    )
    cones = [_cone(light) for light in spots]
    _write(prog, "u_spot_pos", [[*light.position, _inv_range2(light)] for light in spots])
    _write(
        prog,
        "u_spot_dir",
        [[*light.direction, scale] for light, (scale, _) in zip(spots, cones, strict=True)],
    )
    _write(prog, "u_spot_cone", [offset for _, offset in cones])
    _write(prog, "u_spot_radiance", [[c * light.intensity for c in light.color] for light in spots])


def _cone(light: SpotLight) -> tuple[float, float]:
    """KHR_lights_punctual's (scale, offset) of the smooth cone falloff."""
    cos_outer = math.cos(light.outer_cone_angle)
    scale = 1.0 / max(math.cos(light.inner_cone_angle) - cos_outer, 1e-3)
    return scale, -cos_outer * scale
