"""What the glTF importer hands to the renderer: plain numpy arrays, already in world space.

This is the one interface between `renderer/gltf/` (reading an untrusted file) and
`renderer/render/` (drawing it); neither side knows how the other works. Everything here is
validated: indices are in range, arrays have matching lengths, images are decoded RGBA8.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

# GL sampler enums, as glTF stores them.
NEAREST, LINEAR = 9728, 9729
NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST = 9984, 9985
NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR = 9986, 9987
CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT = 33071, 33648, 10497


class GltfError(ValueError):
    """A file the importer refuses; `path` is the JSON path of the culprit
    (`accessors[4]`, `meshes[2].primitives[0].indices`, `extensionsRequired[0]`)."""

    def __init__(self, path: str, message: str) -> None:
        super().__init__(f"{path}: {message}")
        self.path = path
        self.message = message


@dataclass(frozen=True)
class Sampler:
    mag_filter: int = LINEAR
    min_filter: int = LINEAR_MIPMAP_LINEAR  # glTF leaves the default to the implementation
    wrap_s: int = REPEAT
    wrap_t: int = REPEAT

    @property
    def mipmaps(self) -> bool:
        return self.min_filter in (
            NEAREST_MIPMAP_NEAREST,
            LINEAR_MIPMAP_NEAREST,
            NEAREST_MIPMAP_LINEAR,
            LINEAR_MIPMAP_LINEAR,
        )


@dataclass(frozen=True)
class TextureRef:
    """A material's use of a texture: which image, how it is sampled, which UV set, and the
    KHR_texture_transform as a 3x3 matrix applied to (u, v, 1) before sampling."""

    image: int  # index into ImportedScene.images
    sampler: Sampler = field(default_factory=Sampler)
    texcoord: int = 0  # 0 or 1
    transform: np.ndarray = field(default_factory=lambda: np.eye(3, dtype=np.float32))


@dataclass(frozen=True)
class Layers:
    """The KHR_materials_* layers over the metallic-roughness base (renderer/gltf/layers.py
    reads them; docs/gltf.md says how each is drawn). The defaults are the core material."""

    ior: float = 1.5  # KHR_materials_ior
    specular: float = 1.0  # KHR_materials_specular: weight (texture A)
    specular_texture: TextureRef | None = None
    specular_color: tuple[float, float, float] = (1.0, 1.0, 1.0)  # F0 tint (texture RGB, sRGB)
    specular_color_texture: TextureRef | None = None
    clearcoat: float = 0.0  # KHR_materials_clearcoat (texture R)
    clearcoat_texture: TextureRef | None = None
    clearcoat_roughness: float = 0.0  # (texture G)
    clearcoat_roughness_texture: TextureRef | None = None
    clearcoat_normal_texture: TextureRef | None = None
    clearcoat_normal_scale: float = 1.0
    sheen_color: tuple[float, float, float] = (0.0, 0.0, 0.0)  # KHR_materials_sheen (RGB, sRGB)
    sheen_color_texture: TextureRef | None = None
    sheen_roughness: float = 0.0  # (texture A)
    sheen_roughness_texture: TextureRef | None = None
    transmission: float = 0.0  # KHR_materials_transmission (texture R)
    transmission_texture: TextureRef | None = None
    thickness: float = 0.0  # KHR_materials_volume: 0 is thin-walled (texture G)
    thickness_texture: TextureRef | None = None
    attenuation_distance: float = float("inf")
    attenuation_color: tuple[float, float, float] = (1.0, 1.0, 1.0)

    @property
    def dielectric_f0(self) -> float:
        """((ior - 1) / (ior + 1))^2, 0.04 for the default 1.5."""
        return ((self.ior - 1.0) / (self.ior + 1.0)) ** 2


@dataclass(frozen=True)
class MaterialData:
    """glTF metallic-roughness material. Colour factors are linear; textures marked sRGB in
    the spec (baseColor, emissive) are decoded by the renderer, not here."""

    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_color_texture: TextureRef | None = None
    metallic: float = 1.0
    roughness: float = 1.0
    metallic_roughness_texture: TextureRef | None = None  # G roughness, B metallic
    normal_texture: TextureRef | None = None
    normal_scale: float = 1.0
    occlusion_texture: TextureRef | None = None  # R channel
    occlusion_strength: float = 1.0
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)  # factor * emissive_strength
    emissive_texture: TextureRef | None = None
    alpha_mode: Literal["OPAQUE", "MASK", "BLEND"] = "OPAQUE"
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    unlit: bool = False  # KHR_materials_unlit
    layers: Layers = field(default_factory=Layers)


@dataclass(frozen=True)
class DrawItem:
    """One primitive of one node instance, baked into world space as indexed triangles.

    Triangles are wound counter-clockwise seen from their front in world space: the importer
    already reversed the winding of instances whose world matrix has a negative determinant.
    Optional attributes are None when the file has none (the renderer then uses defaults:
    flat normals are already filled in by the importer, so `normals` is always set)."""

    positions: np.ndarray  # (V, 3) float32, world space
    normals: np.ndarray  # (V, 3) float32, world space, unit
    indices: np.ndarray  # (T*3,) uint32, every index < V
    material: int  # index into ImportedScene.materials (the default material appended last)
    tangents: np.ndarray | None = None  # (V, 4) float32, world xyz + handedness w
    uv0: np.ndarray | None = None  # (V, 2) float32
    uv1: np.ndarray | None = None  # (V, 2) float32
    colors: np.ndarray | None = None  # (V, 4) float32 linear, COLOR_0 (alpha 1 for vec3)
    node: int = -1  # the glTF node it came from (for messages and sorting)

    @property
    def triangle_count(self) -> int:
        return len(self.indices) // 3


@dataclass(frozen=True)
class LightData:
    """A KHR_lights_punctual light placed in the world. `intensity` is the file's own value
    (lux for directional, candela for point and spot); the request mapping is documented in
    the README and done by the renderer."""

    type: Literal["directional", "point", "spot"]
    color: tuple[float, float, float]
    intensity: float
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)  # the way the light travels
    range: float | None = None
    inner_cone_angle: float = 0.0
    outer_cone_angle: float = float(np.pi / 4)


@dataclass(frozen=True)
class ImportedScene:
    """One scene of a glTF file, ready to draw."""

    items: list[DrawItem]
    materials: list[MaterialData]
    images: list[np.ndarray]  # (H, W, 4) uint8 RGBA, top row first (as the file stores it)
    lights: list[LightData]
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    warnings: list[str] = field(default_factory=list)

    @property
    def triangle_count(self) -> int:
        return sum(item.triangle_count for item in self.items)

    @property
    def nbytes(self) -> int:
        """What it costs to hold (and roughly what it costs on the GPU)."""
        total = sum(img.nbytes for img in self.images)
        for item in self.items:
            for arr in (
                item.positions,
                item.normals,
                item.indices,
                item.tangents,
                item.uv0,
                item.uv1,
                item.colors,
            ):
                if arr is not None:
                    total += arr.nbytes
        return total


@dataclass(frozen=True)
class SceneInfo:
    """What `POST /scenes` answers about a validated file (counts over the whole file,
    triangles and bounds for its default scene)."""

    triangles: int
    nodes: int
    meshes: int
    materials: int
    textures: int
    lights: int
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    extensions_used: list[str]
    warnings: list[str]
    scenes: int = 1  # how many scenes the file has
    default_scene: int = 0  # the file's `scene`, else 0
    scene_triangles: list[int] = field(default_factory=list)  # triangles of each scene
    variants: list[str] = field(default_factory=list)  # KHR_materials_variants names
