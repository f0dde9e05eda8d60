"""Punctual lights: directional, point and spot (KHR_lights_punctual's)."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, field_validator

from .fields import Bool, Color, Direction, Float, Length, NonNeg, Strict, Vec3, nonzero


class DirectionalLight(Strict):
    """Light arriving from infinitely far away; `direction` is the way the light travels."""

    type: Literal["directional"] = Field(description="Light kind.", examples=["directional"])
    name: str | None = Field(
        None,
        max_length=64,
        description="Optional name, unique in `scene.lights` (a `sky` background's `sun_light`).",
        examples=["sun"],
    )
    direction: Direction = Field(
        (0.0, -1.0, 0.0),
        description="Direction the light travels (normalised).",
        examples=[(-0.4, -1.0, -0.3)],
    )
    color: Color = Field(
        (1.0, 1.0, 1.0), description="Linear RGB tint.", examples=[(1.0, 1.0, 1.0)]
    )
    intensity: NonNeg = Field(3.0, description="Illuminance scale (lux-like).", examples=[3.0])
    shadows: Bool = Field(
        True, description="Cast shadows (a shadow map rendered once per probe).", examples=[True]
    )

    _unit = field_validator("direction")(nonzero)


class PointLight(Strict):
    """Omnidirectional light with inverse-square falloff, smoothly windowed to zero at `range`."""

    type: Literal["point"] = Field(description="Light kind.", examples=["point"])
    position: Vec3 = Field(description="World position, metres.", examples=[(0.0, 3.0, 0.0)])
    color: Color = Field(
        (1.0, 1.0, 1.0), description="Linear RGB tint.", examples=[(1.0, 1.0, 1.0)]
    )
    intensity: NonNeg = Field(20.0, description="Intensity (candela-like).", examples=[20.0])
    range: Length | None = Field(
        None,
        description="Distance where the light fades to zero; null for pure inverse-square.",
        examples=[10.0],
    )
    shadows: Bool = Field(
        True, description="Cast shadows (a shadow map rendered once per probe).", examples=[True]
    )


class SpotLight(Strict):
    """A cone of light (KHR_lights_punctual's spot): inverse-square falloff windowed at
    `range`, times a smooth falloff from full inside `inner_cone_angle` to zero at
    `outer_cone_angle`, both measured from `direction`."""

    type: Literal["spot"] = Field(description="Light kind.", examples=["spot"])
    position: Vec3 = Field(description="World position, metres.", examples=[(0.0, 3.0, 0.0)])
    direction: Direction = Field(
        (0.0, 0.0, -1.0),
        description="Direction the cone points, the way the light travels (normalised).",
        examples=[(0.0, -1.0, 0.0)],
    )
    color: Color = Field(
        (1.0, 1.0, 1.0), description="Linear RGB tint.", examples=[(1.0, 1.0, 1.0)]
    )
    intensity: NonNeg = Field(
        20.0, description="Intensity on the axis (candela-like).", examples=[20.0]
    )
    range: Length | None = Field(
        None,
        description="Distance where the light fades to zero; null for pure inverse-square.",
        examples=[10.0],
    )
    inner_cone_angle: Annotated[Float, Field(ge=0, lt=math.pi / 2)] = Field(
        0.0, description="Radians from the axis where the falloff starts.", examples=[0.0]
    )
    outer_cone_angle: Annotated[Float, Field(gt=0, le=math.pi / 2)] = Field(
        math.pi / 4,
        description="Radians from the axis where the light ends (> inner_cone_angle).",
        examples=[0.7853981633974483],
    )
    shadows: Bool = Field(
        True, description="Cast shadows (a shadow map rendered once per probe).", examples=[True]
    )

    _unit = field_validator("direction")(nonzero)


Light = Annotated[DirectionalLight | PointLight | SpotLight, Field(discriminator="type")]
