"""What the probe sees: background, ambient, lights, objects and the glTF scene."""

from __future__ import annotations

from typing import Annotated

from pydantic import BeforeValidator, Field

from .background import Background, ColorBackground
from .examples import LIGHTS_EXAMPLE, OBJECTS_EXAMPLE
from .fields import Color, Int, NonNeg, Strict
from .gltf_ref import GltfRef, gltf_short_form
from .lights import Light
from .objects import SceneObject


class Scene(Strict):
    """What the probe sees."""

    background: Background = Field(
        default_factory=lambda: ColorBackground(type="color"),
        description="Sky seen where no object is hit.",
        examples=[
            {
                "type": "gradient",
                "zenith": [0.2, 0.4, 0.9],
                "horizon": [0.8, 0.85, 0.9],
                "ground": [0.25, 0.22, 0.2],
            }
        ],
    )
    ambient: Color = Field(
        (0.03, 0.03, 0.03), description="Constant ambient radiance.", examples=[(0.03, 0.03, 0.03)]
    )
    lights: list[Light] = Field(
        default_factory=list, description="Punctual lights.", examples=[LIGHTS_EXAMPLE]
    )
    objects: list[SceneObject] = Field(
        default_factory=list, description="Geometry.", examples=[OBJECTS_EXAMPLE]
    )
    shadow_map_size: Annotated[Int, Field(ge=16)] = Field(
        1024,
        description="Edge in texels of each light's shadow map (at most "
        "CUBEPROBE_MAX_SHADOW_MAP_SIZE).",
        examples=[1024],
    )
    sky_light: NonNeg = Field(
        1.0,
        description="Scale of the environment light (the sky, and with bounces the scene "
        "around the probe) on surfaces; 0 turns it and the bounces off.",
        examples=[1.0],
    )
    bounces: Annotated[Int, Field(ge=0, le=3)] = Field(
        1,
        description="Reflection bounces: 0 lights surfaces by the sky seen from the probe; "
        "k lights them by the probe of bounce k-1 (docs/lighting.md, Sky light and bounces).",
        examples=[1],
    )
    gltf: Annotated[GltfRef | None, BeforeValidator(gltf_short_form)] = Field(
        None,
        description="A stored glTF scene (id, or {id, scene, lights}); the fields above add to it.",
        examples=[None],
    )
