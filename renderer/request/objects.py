"""Scene objects (sphere, box, plane, mesh) and their material."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from .examples import MATERIAL_EXAMPLE
from .fields import (
    Albedo,
    Color,
    Direction,
    Index,
    Int,
    Length,
    Strict,
    Unit,
    UnitComponent,
    Vec3,
    nonzero,
)

SPHERE_SEGMENTS_DEFAULT = (32, 16)


class Material(Strict):
    """Metallic-roughness material; colours are linear RGB."""

    color: Albedo = Field(
        (0.8, 0.8, 0.8),
        description="Base colour (albedo), linear RGB in [0, 1].",
        examples=[(0.8, 0.2, 0.2)],
    )
    emissive: Color = Field(
        (0.0, 0.0, 0.0),
        description="Emitted radiance, linear RGB, >= 0.",
        examples=[(0.0, 0.0, 0.0)],
    )
    roughness: Unit = Field(
        0.5, description="Perceptual roughness in [0, 1] (GGX alpha = r^2).", examples=[0.5]
    )
    metallic: Unit = Field(0.0, description="Metalness in [0, 1].", examples=[0.0])


class Sphere(Strict):
    """UV sphere tessellated with `segments` (longitude, latitude) subdivisions."""

    type: Literal["sphere"] = Field(description="Object kind.", examples=["sphere"])
    center: Vec3 = Field(description="Centre, metres.", examples=[(0.0, 1.0, -3.0)])
    radius: Length = Field(1.0, description="Radius, metres.", examples=[1.0])
    segments: tuple[Annotated[Int, Field(ge=3, le=512)], Annotated[Int, Field(ge=2, le=256)]] = (
        Field(
            SPHERE_SEGMENTS_DEFAULT,
            description="Longitude and latitude subdivisions.",
            examples=[(32, 16)],
        )
    )
    material: Material = Field(
        default_factory=Material, description="Surface material.", examples=[MATERIAL_EXAMPLE]
    )


class Box(Strict):
    """Box centred at `center` with edge lengths `size`, rotated by a unit quaternion."""

    type: Literal["box"] = Field(description="Object kind.", examples=["box"])
    center: Vec3 = Field(description="Centre, metres.", examples=[(2.0, 0.5, 0.0)])
    size: tuple[Length, Length, Length] = Field(
        (1.0, 1.0, 1.0), description="Edge lengths, metres.", examples=[(1.0, 1.0, 1.0)]
    )
    rotation: tuple[UnitComponent, UnitComponent, UnitComponent, UnitComponent] = Field(
        (0.0, 0.0, 0.0, 1.0),
        description="Quaternion (x, y, z, w); normalised on input.",
        examples=[(0.0, 0.0, 0.0, 1.0)],
    )
    material: Material = Field(
        default_factory=Material, description="Surface material.", examples=[MATERIAL_EXAMPLE]
    )

    _unit = field_validator("rotation")(nonzero)


class Plane(Strict):
    """Two-sided rectangle. Width runs along u = normalize(Y x n) (+X when n is parallel to Y),
    height along v = n x u."""

    type: Literal["plane"] = Field(description="Object kind.", examples=["plane"])
    center: Vec3 = Field((0.0, 0.0, 0.0), description="Centre, metres.", examples=[(0.0, 0.0, 0.0)])
    normal: Direction = Field(
        (0.0, 1.0, 0.0), description="Normal (normalised on input).", examples=[(0.0, 1.0, 0.0)]
    )
    size: tuple[Length, Length] = Field(
        (10.0, 10.0), description="Width and height, metres.", examples=[(20.0, 20.0)]
    )
    material: Material = Field(
        default_factory=Material, description="Surface material.", examples=[MATERIAL_EXAMPLE]
    )

    _unit = field_validator("normal")(nonzero)


class Mesh(Strict):
    """Indexed triangle mesh in world space."""

    type: Literal["mesh"] = Field(description="Object kind.", examples=["mesh"])
    positions: list[Vec3] = Field(
        min_length=3,
        description="Vertex positions, metres.",
        examples=[[(0, 0, 0), (1, 0, 0), (0, 1, 0)]],
    )
    indices: list[tuple[Index, Index, Index]] = Field(
        min_length=1,
        description="Triangles as vertex index triples (JSON integers).",
        examples=[[(0, 1, 2)]],
    )
    normals: list[Vec3] | None = Field(
        None, description="Per-vertex normals; flat normals when absent.", examples=[None]
    )
    material: Material = Field(
        default_factory=Material, description="Surface material.", examples=[MATERIAL_EXAMPLE]
    )


SceneObject = Annotated[Sphere | Box | Plane | Mesh, Field(discriminator="type")]
