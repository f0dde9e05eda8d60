"""The sky: a colour, a gradient, the debug direction sky, an uploaded image or the
physical (Hosek-Wilkie) sky with its sun."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from .fields import Albedo, Bool, Color, Direction, Float, NonNeg, Strict, nonzero


class ColorBackground(Strict):
    """A constant sky."""

    type: Literal["color"] = Field(description="Background kind.", examples=["color"])
    color: Color = Field(
        (0.5, 0.7, 1.0), description="Sky radiance, linear RGB.", examples=[(0.5, 0.7, 1.0)]
    )


class GradientBackground(Strict):
    """Zenith to horizon above the horizon, horizon to ground colour below it."""

    type: Literal["gradient"] = Field(description="Background kind.", examples=["gradient"])
    zenith: Color = Field(
        (0.2, 0.4, 0.9), description="Radiance straight up.", examples=[(0.2, 0.4, 0.9)]
    )
    horizon: Color = Field(
        (0.8, 0.85, 0.9), description="Radiance at the horizon.", examples=[(0.8, 0.85, 0.9)]
    )
    ground: Color = Field(
        (0.25, 0.22, 0.2), description="Radiance below the horizon.", examples=[(0.25, 0.22, 0.2)]
    )


class DirectionBackground(Strict):
    """Debug sky: radiance = 0.5*d + 0.5 for the unit view direction d."""

    type: Literal["direction"] = Field(description="Background kind.", examples=["direction"])


IMAGE_ID_PATTERN = r"^[0-9a-f]{64}$"


class ImageBackground(Strict):
    """An uploaded HDR environment image (POST /images): equirect or a cross/strip layout."""

    type: Literal["image"] = Field(description="Background kind.", examples=["image"])
    image: str = Field(
        pattern=IMAGE_ID_PATTERN,
        description="Image id: SHA-256 hex of the uploaded bytes (POST /images).",
        examples=["0" * 64],
    )
    rotation: Annotated[Float, Field(ge=-360, le=360)] = Field(
        0.0,
        description="Degrees about +Y, right-handed (counter-clockwise seen from above): "
        "with 90, what the image shows at +X is seen at -Z.",
        examples=[0.0],
    )
    intensity: NonNeg = Field(1.0, description="Scale of the image's radiance.", examples=[1.0])
    seam: Literal["fov", "none"] = Field(
        "fov",
        description="Cross and strip images only: the seam mode they were rendered with "
        "(our default 'fov'); equirect images must keep the default.",
        examples=["fov"],
    )


class SkyBackground(Strict):
    """The Hosek-Wilkie 2012 clear sky (RGB) with the sun: its disc in the sky and a
    directional light of its irradiance that casts shadows (docs/lighting.md)."""

    type: Literal["sky"] = Field(description="Background kind.", examples=["sky"])
    # The sun one way at most (renderer/validate.py); none of them: elevation 45, azimuth 0.
    sun_elevation: Annotated[Float, Field(ge=0, le=90)] | None = Field(
        None, description="Degrees of the sun above the horizon (default 45).", examples=[45.0]
    )
    sun_azimuth: Annotated[Float, Field(ge=-360, le=360)] | None = Field(
        None,
        description="Degrees about +Y from -Z towards +X (clockwise seen from above): "
        "0 puts the sun towards -Z, 90 towards +X (default 0).",
        examples=[0.0],
    )
    sun_direction: Direction | None = Field(
        None,
        description="Instead of the angles: the way the sunlight travels (normalised; a "
        "directional light's `direction`), level or downwards (y <= 0).",
        examples=[(-0.5, -0.7, -0.5)],
    )
    sun_light: str | None = Field(
        None,
        max_length=64,
        description="Instead of the angles: the `name` of a directional light in "
        "`scene.lights` that is the sun; its direction sets the sky's sun, its colour "
        "and intensity stay as written, and no second sun light is added.",
        examples=["sun"],
    )
    turbidity: Annotated[Float, Field(ge=1, le=10)] = Field(
        3.0, description="Haze: 1 a very clear sky, 10 a hazy one.", examples=[3.0]
    )
    albedo: Albedo = Field(
        (0.3, 0.3, 0.3),
        description="Ground albedo the sky's light is modelled with, linear RGB 0..1.",
        examples=[(0.3, 0.3, 0.3)],
    )
    intensity: NonNeg = Field(
        1.0, description="Scale of the sky's and the sun's radiance.", examples=[1.0]
    )
    sun: Bool = Field(
        True,
        description="Add the sun: its disc in the sky and a directional light (with "
        "shadows) of its irradiance; false leaves the sky without a sun.",
        examples=[True],
    )
    sun_disc: Bool = Field(
        True,
        description="Draw the sun's disc in the sky when `sun` is on; its light reaches "
        "surfaces through the directional light either way.",
        examples=[True],
    )

    @field_validator("sun_direction")
    @classmethod
    def _unit(cls, v: tuple[float, float, float] | None) -> tuple[float, ...] | None:
        return None if v is None else nonzero(v)


Background = Annotated[
    ColorBackground
    | GradientBackground
    | DirectionBackground
    | ImageBackground
    | SkyBackground,
    Field(discriminator="type"),
]
