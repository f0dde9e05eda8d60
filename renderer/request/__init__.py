"""The render request: one pydantic model shared by the CLI, the service and batches.

Structural rules (types, ranges, unknown fields, finite numbers) live on the models;
rules that need the limits or span several fields live in `validate_request`, which
reports them with the location of the offending field, exactly like pydantic does.

The models live in this package's modules by concern; every name is importable from here.
"""

from .background import (
    IMAGE_ID_PATTERN,
    Background,
    ColorBackground,
    DirectionBackground,
    GradientBackground,
    ImageBackground,
    SkyBackground,
)
from .examples import LIGHTS_EXAMPLE, MATERIAL_EXAMPLE, OBJECTS_EXAMPLE
from .fields import (
    MAX_COORD,
    MAX_EXPOSURE,
    MAX_RADIANCE,
    MIN_EXPOSURE,
    MIN_LENGTH,
    Albedo,
    Bool,
    Color,
    Coord,
    Direction,
    Float,
    Index,
    Int,
    Length,
    NonNeg,
    Strict,
    Unit,
    UnitComponent,
    Vec3,
)
from .gltf_ref import SCENE_ID_PATTERN, GltfRef
from .json_body import InvalidJSON, parse_json
from .lights import DirectionalLight, Light, PointLight, SpotLight
from .objects import SPHERE_SEGMENTS_DEFAULT, Box, Material, Mesh, Plane, SceneObject, Sphere
from .render_request import MEDIA_TYPES, Layout, RenderRequest
from .scene import Scene

__all__ = [
    "IMAGE_ID_PATTERN",
    "LIGHTS_EXAMPLE",
    "MATERIAL_EXAMPLE",
    "MAX_COORD",
    "MAX_EXPOSURE",
    "MAX_RADIANCE",
    "MEDIA_TYPES",
    "MIN_EXPOSURE",
    "MIN_LENGTH",
    "OBJECTS_EXAMPLE",
    "SCENE_ID_PATTERN",
    "SPHERE_SEGMENTS_DEFAULT",
    "Albedo",
    "Background",
    "Bool",
    "Box",
    "Color",
    "ColorBackground",
    "Coord",
    "Direction",
    "DirectionBackground",
    "DirectionalLight",
    "Float",
    "GltfRef",
    "GradientBackground",
    "ImageBackground",
    "Index",
    "Int",
    "InvalidJSON",
    "Layout",
    "Length",
    "Light",
    "Material",
    "Mesh",
    "NonNeg",
    "Plane",
    "PointLight",
    "RenderRequest",
    "Scene",
    "SceneObject",
    "SkyBackground",
    "Sphere",
    "SpotLight",
    "Strict",
    "Unit",
    "UnitComponent",
    "Vec3",
    "parse_json",
]
