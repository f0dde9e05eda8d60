"""The render request: one pydantic model shared by the CLI, the service and batches.

Structural rules (types, ranges, unknown fields, finite numbers) live on the models;
rules that need the limits or span several fields live in `validate_request`, which
reports them with the location of the offending field, exactly like pydantic does.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import pydantic_core
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    field_validator,
)
from pydantic_core import PydanticCustomError

SPHERE_SEGMENTS_DEFAULT = (32, 16)
# File extension -> media type of every output the service delivers.
MEDIA_TYPES = {
    "png": "image/png",
    "ktx2": "image/ktx2",
    "dds": "image/vnd-ms.dds",
    "zip": "application/zip",
    "json": "application/json",
}


class InvalidJSON(ValueError):
    """The bytes are not a JSON text (RFC 8259): syntax, encoding, NaN or Infinity."""


def parse_json(body: bytes | str) -> Any:
    """The one JSON parser of every request body and request file: UTF-8 only (a BOM or a
    UTF-16/32 text is refused, not guessed). NaN and Infinity literals are read as floats so
    that the models refuse them naming the field (every number must be finite), as they
    refuse 1e400."""
    if isinstance(body, bytes):
        if body.startswith(b"\xef\xbb\xbf"):
            raise InvalidJSON("a byte-order mark is not allowed: send UTF-8 without one")
        if body[:2] in (b"\xff\xfe", b"\xfe\xff") or b"\x00" in body[:4]:
            raise InvalidJSON("the body must be UTF-8 (this looks like UTF-16 or UTF-32)")
    try:
        return pydantic_core.from_json(body, allow_inf_nan=True)
    except ValueError as exc:
        raise InvalidJSON(str(exc)) from None


def _reject_non_numbers(value: Any) -> Any:
    # pydantic's lax mode would turn "2" or true into numbers; a probe request should not.
    if isinstance(value, bool | str | bytes):
        raise PydanticCustomError("number_type", "Input should be a number")
    return value


# Strict floats take JSON integers and floats but not true or "2" (lax mode would), and are
# checked in pydantic's core: a per-number Python validator made a 300k-vertex mesh take
# 1.1 s to validate instead of 0.4 s.
#
# Every float is bounded, so that nothing the renderer derives from it (1/range^2, products
# of intensity, colour and exposure, float32 vertex data) can overflow, underflow to zero or
# lose all precision: a finite value the model accepts always renders.
MAX_COORD = 1e6  # metres: positions, centres, sizes (float32 keeps ~6 cm at 1e6 m)
MIN_LENGTH = 1e-6  # metres: the smallest radius, size, range or near distance
MAX_RADIANCE = 1e6  # colours, emissive, sky and ambient radiance, light intensities
MIN_EXPOSURE, MAX_EXPOSURE = 1e-6, 1e6
Float = Annotated[float, Field(strict=True)]
Int = Annotated[int, BeforeValidator(_reject_non_numbers)]  # 2.0 is accepted as 2
Bool = Annotated[bool, Field(strict=True)]  # JSON true/false only: lax mode takes 0, "yes"
Index = Annotated[int, Field(ge=0, strict=True)]  # JSON integers only: there may be millions
Coord = Annotated[Float, Field(ge=-MAX_COORD, le=MAX_COORD)]
NonNeg = Annotated[Float, Field(ge=0, le=MAX_RADIANCE)]
Length = Annotated[Float, Field(ge=MIN_LENGTH, le=MAX_COORD)]
Unit = Annotated[Float, Field(ge=0, le=1)]
# Vectors normalised on input (math.hypot, in float64) take any finite components.
UnitComponent = Float
Vec3 = tuple[Coord, Coord, Coord]
Direction = tuple[UnitComponent, UnitComponent, UnitComponent]
Color = tuple[NonNeg, NonNeg, NonNeg]
Albedo = tuple[Unit, Unit, Unit]


MATERIAL_EXAMPLE = {
    "color": [0.8, 0.2, 0.2],
    "emissive": [0, 0, 0],
    "roughness": 0.4,
    "metallic": 0.0,
}
LIGHTS_EXAMPLE = [{"type": "directional", "direction": [-0.4, -1.0, -0.3], "intensity": 3.0}]
OBJECTS_EXAMPLE = [
    {"type": "sphere", "center": [0, 1, -3], "radius": 1.0, "material": MATERIAL_EXAMPLE},
    {"type": "plane", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [20, 20]},
]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


def _nonzero(v: tuple[float, ...]) -> tuple[float, ...]:
    n = math.hypot(*v)  # no overflow for huge components, unlike a sum of squares
    if n < 1e-12:
        raise ValueError("must not be the zero vector")
    return tuple(c / n for c in v)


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


class DirectionalLight(Strict):
    """Light arriving from infinitely far away; `direction` is the way the light travels."""

    type: Literal["directional"] = Field(description="Light kind.", examples=["directional"])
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

    _unit = field_validator("direction")(_nonzero)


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

    _unit = field_validator("direction")(_nonzero)


Light = Annotated[DirectionalLight | PointLight | SpotLight, Field(discriminator="type")]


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

    _unit = field_validator("rotation")(_nonzero)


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

    _unit = field_validator("normal")(_nonzero)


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


SCENE_ID_PATTERN = r"^[0-9a-f]{64}$"


def _gltf_short_form(value: Any) -> Any:
    # "gltf": "<id>" is short for {"id": "<id>"}.
    return {"id": value} if isinstance(value, str) else value


class GltfRef(Strict):
    """A stored glTF file (POST /scenes) that the scene adds its own fields to."""

    id: str = Field(
        pattern=SCENE_ID_PATTERN,
        description="Scene id: SHA-256 hex of the uploaded bytes (POST /scenes).",
        examples=["0" * 64],
    )
    scene: Annotated[int, Field(ge=0, strict=True)] | None = Field(
        None, description="Which of the file's scenes; null: its `scene`, else 0.", examples=[None]
    )
    lights: Bool = Field(True, description="Use the file's KHR_lights_punctual lights.")
    shadows: Bool = Field(True, description="The file's lights cast shadows.")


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
        "k lights them by the probe of bounce k-1 (README, Sky light and bounces).",
        examples=[1],
    )
    gltf: Annotated[GltfRef | None, BeforeValidator(_gltf_short_form)] = Field(
        None,
        description="A stored glTF scene (id, or {id, scene, lights}); the fields above add to it.",
        examples=[None],
    )


Layout = Literal[
    "cross-horizontal", "cross-vertical", "strip-horizontal", "strip-vertical", "equirect", "faces"
]


class RenderRequest(Strict):
    """One cube-map probe: where it sits, what it sees and how it is delivered."""

    # The bounds are checked in validate.py with the limits (one wording for every size
    # error: "must be at least 1", "... at least 2 with seam 'fov'", "... at most 2048");
    # the schema states them with the default limit.
    size: Int = Field(
        256,
        description="Face edge in texels: 1 (seam 'none' only) or 2 to CUBEPROBE_MAX_SIZE "
        "(default 2048).",
        examples=[256],
        json_schema_extra={"minimum": 1, "maximum": 2048},
    )
    position: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="Probe centre in world space (right-handed, +Y up, metres).",
        examples=[(0.0, 1.5, 0.0)],
    )
    near: Length = Field(0.05, description="Near clip distance, metres.", examples=[0.05])
    far: Length = Field(
        1000.0, description="Far clip distance, metres (> near).", examples=[1000.0]
    )
    seam: Literal["fov", "none"] = Field(
        "fov",
        description="'fov': fov = 2*atan(s/(s-0.5)), "
        "s = size/2, edge texels shared by adjacent faces; "
        "'none': 90 degrees.",
        examples=["fov"],
    )
    format: Literal["png", "ktx2", "dds", "sh"] = Field(
        "png",
        description="Output container; 'sh': JSON of 9 spherical-harmonic coefficients.",
        examples=["png"],
    )
    layout: Layout = Field(
        "cross-horizontal",
        description="PNG only: how the six faces are arranged.",
        examples=["cross-horizontal"],
    )
    pixel: Literal["rgba8", "rgba16f"] = Field(
        "rgba8",
        description="'rgba8' sRGB-encoded; 'rgba16f' linear half floats (ktx2, dds).",
        examples=["rgba8"],
    )
    mipmaps: Bool = Field(
        False,
        description="KTX2 and DDS: full chain down to 1x1, each level seam-free.",
        examples=[False],
    )
    supercompression: Literal["none", "zstd"] = Field(
        "none", description="KTX2 only: per-level zstd.", examples=["none"]
    )
    filter: Literal["none", "ggx", "lambertian"] = Field(
        "none",
        description="'none': radiance; 'ggx': KTX2 chain, level L prefiltered at roughness "
        "L/(levels-1); 'lambertian': irradiance map (1/pi) * integral of L max(0, n.w) dw.",
        examples=["none"],
    )
    samples: Annotated[Literal[1, 4, 8], BeforeValidator(_reject_non_numbers)] = Field(
        1, description="Anti-aliasing samples per texel.", examples=[1]
    )
    exposure: Annotated[Float, Field(ge=MIN_EXPOSURE, le=MAX_EXPOSURE)] = Field(
        1.0, description="Scale applied to all radiance before encoding.", examples=[1.0]
    )
    scene: Scene = Field(
        default_factory=Scene,
        description="The scene to render.",
        examples=[
            {
                "background": {"type": "color", "color": [0.5, 0.7, 1.0]},
                "lights": LIGHTS_EXAMPLE,
                "objects": OBJECTS_EXAMPLE,
            }
        ],
    )

    # Set on a summary (see `summary`): the JSON body the full request is parsed from.
    _source: bytes | None = PrivateAttr(None)

    def summary(self, body: bytes) -> RenderRequest:
        """This request without its scene, carrying the `body` it was validated from: cheap
        to pickle between processes; `full()` gives the whole request back."""
        # The scene's glTF reference stays: scene checks and worker affinity read it.
        out = self.model_copy(update={"scene": Scene(gltf=self.scene.gltf)})
        out._source = body
        return out

    def full(self) -> RenderRequest:
        """The whole request a summary stands for (the request itself if it is not one)."""
        if self._source is None:
            return self
        # The body's scene with this request's fields, which validation may have put in
        # their same-output form (validate.same_output_form): the key's meaning.
        scene = RenderRequest.model_validate(parse_json(self._source)).scene
        out = self.model_copy(update={"scene": scene})
        out._source = None
        return out

    @property
    def extension(self) -> str:
        if self.format in ("ktx2", "dds"):
            return self.format
        if self.format == "sh":
            return "json"
        return "zip" if self.layout == "faces" else "png"

    @property
    def media_type(self) -> str:
        return MEDIA_TYPES[self.extension]
