"""The top-level request: where the probe sits, what it sees and how it is delivered."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field, PrivateAttr

from .examples import LIGHTS_EXAMPLE, OBJECTS_EXAMPLE
from .fields import (
    MAX_EXPOSURE,
    MIN_EXPOSURE,
    Bool,
    Float,
    Int,
    Length,
    Strict,
    Vec3,
    reject_non_numbers,
)
from .json_body import parse_json
from .scene import Scene

# File extension -> media type of every output the service delivers.
MEDIA_TYPES = {
    "png": "image/png",
    "ktx2": "image/ktx2",
    "dds": "image/vnd-ms.dds",
    "zip": "application/zip",
    "json": "application/json",
}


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
    pixel: Literal["rgba8", "rgba16f", "bc7", "bc6h", "astc-4x4"] = Field(
        "rgba8",
        description="'rgba8' sRGB-encoded; 'rgba16f' linear half floats; 'bc7' sRGB and "
        "'bc6h' unsigned linear HDR, block-compressed (ktx2, dds); 'astc-4x4' sRGB, "
        "ASTC 4x4 blocks (ktx2).",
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
    samples: Annotated[Literal[1, 4, 8], BeforeValidator(reject_non_numbers)] = Field(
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
