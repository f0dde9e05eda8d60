"""The sky: a colour, a gradient, the debug direction sky or an uploaded image."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from .fields import Color, Float, NonNeg, Strict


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


Background = Annotated[
    ColorBackground | GradientBackground | DirectionBackground | ImageBackground,
    Field(discriminator="type"),
]
