"""Materials, textures and samplers: glTF metallic-roughness into `MaterialData`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .accessors import Accessors
from .images import decode_image
from .jsonpath import (
    Obj,
    array,
    as_index,
    boolean,
    extension,
    integer,
    item,
    number,
    numbers,
    obj,
    opt_obj,
    string,
)
from .layers import read_layers
from .model import (
    CLAMP_TO_EDGE,
    LINEAR,
    LINEAR_MIPMAP_LINEAR,
    LINEAR_MIPMAP_NEAREST,
    MIRRORED_REPEAT,
    NEAREST,
    NEAREST_MIPMAP_LINEAR,
    NEAREST_MIPMAP_NEAREST,
    REPEAT,
    GltfError,
    MaterialData,
    Sampler,
    TextureRef,
)

MAG = (NEAREST, LINEAR)
MIN = MAG + (
    NEAREST_MIPMAP_NEAREST,
    LINEAR_MIPMAP_NEAREST,
    NEAREST_MIPMAP_LINEAR,
    LINEAR_MIPMAP_LINEAR,
)
WRAP = (CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT)


def uv_transform(
    offset: tuple[float, ...], rotation: float, scale: tuple[float, ...]
) -> np.ndarray:
    """KHR_texture_transform as its spec composes it: T * R * S (scale first, then the
    rotation, then the offset), R = [[cos, sin], [-sin, cos]] as the spec's matrix is laid
    out (a counter-clockwise turn of the UVs, v pointing down; the spec's own example, the
    lower-left quadrant turned clockwise, pins the sign). Applied to (u, v, 1)."""
    c, s = math.cos(rotation), math.sin(rotation)
    t = np.array([[1.0, 0.0, offset[0]], [0.0, 1.0, offset[1]], [0.0, 0.0, 1.0]])
    r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    return (t @ r @ np.diag([scale[0], scale[1], 1.0])).astype(np.float32)


class Materials:
    """Builds materials on demand and decodes only the images they use, each once."""

    def __init__(
        self, acc: Accessors, max_pixels: int, max_total: int, warnings: list[str]
    ) -> None:
        self.acc = acc
        self.doc = acc.doc
        self.max_pixels = max_pixels
        self.budget = max_total  # texels left for the file's images together
        self.warnings = warnings
        self.images: list[np.ndarray] = []
        self._image_slot: dict[int, int] = {}
        self.replaced: set[int] = set()  # KTX2 images whose textures use their fallback
        self._materials: dict[int, MaterialData] = {}

    def material(self, index: int) -> MaterialData:
        if index not in self._materials:
            self._materials[index] = self._build(index)
        return self._materials[index]

    def image(self, index: int) -> int:
        if index not in self._image_slot:
            img = decode_image(self.acc, index, self.max_pixels, self.budget)
            self.budget -= img.shape[0] * img.shape[1]
            self.images.append(img)
            self._image_slot[index] = len(self.images) - 1
        return self._image_slot[index]

    def _build(self, i: int) -> MaterialData:
        where = f"materials[{i}]"
        m = obj(self.doc["materials"][i], where)
        pbr_path = f"{where}.pbrMetallicRoughness"
        pbr = opt_obj(m, "pbrMetallicRoughness", where)
        emissive = self._unit(
            numbers(m, "emissiveFactor", where, (0.0, 0.0, 0.0), 0.0), where, "emissiveFactor"
        )
        strength_ext = extension(m, "KHR_materials_emissive_strength", where)
        if strength_ext is not None:
            k = number(
                strength_ext,
                "emissiveStrength",
                f"{where}.extensions.KHR_materials_emissive_strength",
                1.0,
                0.0,
            )
            emissive = tuple(e * k for e in emissive)
        alpha_mode = string(m, "alphaMode", where, "OPAQUE")
        if alpha_mode not in ("OPAQUE", "MASK", "BLEND"):
            raise GltfError(f"{where}.alphaMode", f"unknown alpha mode {alpha_mode!r}")
        normal = self._texture(m, "normalTexture", where)
        occlusion = self._texture(m, "occlusionTexture", where)
        r, g, b, a = self._unit(
            numbers(pbr, "baseColorFactor", pbr_path, (1.0, 1.0, 1.0, 1.0), 0.0),
            pbr_path,
            "baseColorFactor",
        )
        e0, e1, e2 = emissive
        return MaterialData(
            base_color=(r, g, b, a),
            base_color_texture=self._texture(pbr, "baseColorTexture", pbr_path),
            metallic=self._unit(
                (number(pbr, "metallicFactor", pbr_path, 1.0, 0.0),), pbr_path, "metallicFactor"
            )[0],
            roughness=self._unit(
                (number(pbr, "roughnessFactor", pbr_path, 1.0, 0.0),), pbr_path, "roughnessFactor"
            )[0],
            metallic_roughness_texture=self._texture(pbr, "metallicRoughnessTexture", pbr_path),
            normal_texture=normal,
            normal_scale=self._info_number(m, "normalTexture", "scale", where, 1.0),
            occlusion_texture=occlusion,
            occlusion_strength=self._info_number(
                m, "occlusionTexture", "strength", where, 1.0, 0.0, 1.0
            ),
            emissive=(e0, e1, e2),
            emissive_texture=self._texture(m, "emissiveTexture", where),
            alpha_mode=alpha_mode,  # type: ignore[arg-type]
            alpha_cutoff=number(m, "alphaCutoff", where, 0.5, 0.0),
            double_sided=boolean(m, "doubleSided", where, False),
            unlit=extension(m, "KHR_materials_unlit", where) is not None,
            layers=read_layers(m, where, self._texture),
        )

    def _unit(self, values: tuple[float, ...], path: str, key: str) -> tuple[float, ...]:
        """Factors the spec bounds to [0, 1]: exporters sometimes write a little more; like
        other viewers, accept it, clamped, with a warning (negative ones are refused)."""
        clamped = tuple(min(v, 1.0) for v in values)
        if clamped != values:
            self.warnings.append(f"{path}.{key}: values above 1 clamped to 1")
        return clamped

    def _info_number(
        self,
        m: Obj,
        key: str,
        field: str,
        where: str,
        default: float,
        lo: float = -math.inf,
        hi: float = math.inf,
    ) -> float:
        if key not in m:
            return default
        return number(obj(m[key], f"{where}.{key}"), field, f"{where}.{key}", default, lo, hi)

    def _texture(self, parent: Obj, key: str, path: str) -> TextureRef | None:
        if key not in parent:
            return None
        where = f"{path}.{key}"
        info = obj(parent[key], where)
        t = as_index(
            info.get("index"), len(array(self.doc, "textures", "")), f"{where}.index", "textures"
        )
        texcoord = integer(info, "texCoord", where, default=0)
        transform = np.eye(3, dtype=np.float32)
        ext = extension(info, "KHR_texture_transform", where)
        if ext is not None:
            ep = f"{where}.extensions.KHR_texture_transform"
            transform = uv_transform(
                numbers(ext, "offset", ep, (0.0, 0.0)),
                number(ext, "rotation", ep, 0.0),
                numbers(ext, "scale", ep, (1.0, 1.0)),
            )
            texcoord = integer(ext, "texCoord", ep, default=texcoord)
        if texcoord > 1:
            self.warnings.append(f"{where}: TEXCOORD_{texcoord} is not supported; used TEXCOORD_0")
            texcoord = 0
        image, sampler = self._source(t)
        return TextureRef(image=image, sampler=sampler, texcoord=texcoord, transform=transform)

    def _source(self, t: int) -> tuple[int, Sampler]:
        where = f"textures[{t}]"
        tex = obj(self.doc["textures"][t], where)
        n_images = len(array(self.doc, "images", ""))
        source: Any = tex.get("source")
        webp = extension(tex, "EXT_texture_webp", where)
        basisu = extension(tex, "KHR_texture_basisu", where)
        if webp is not None:
            source = webp.get("source")
            where_src = f"{where}.extensions.EXT_texture_webp.source"
        else:
            where_src = f"{where}.source"
        if basisu is not None:
            image = self._basisu(basisu, n_images, where, fallback=source is not None)
            if image is not None:
                return image, self._sampler(tex, where)
        if source is None:
            raise GltfError(where, "has no source image")
        image = self.image(as_index(source, n_images, where_src, "images"))
        return image, self._sampler(tex, where)

    def _basisu(self, ext: Obj, n_images: int, where: str, fallback: bool) -> int | None:
        """The KTX2 image is preferred (it is what the file asks for); one that cannot be
        used falls back to the texture's own source with a warning, never a refusal."""
        ep = f"{where}.extensions.KHR_texture_basisu"
        if "source" not in ext:
            if fallback:
                return None
            raise GltfError(ep, "has no source and the texture no fallback source")
        index = as_index(ext["source"], n_images, f"{ep}.source", "images")
        try:
            return self.image(index)
        except GltfError as exc:
            if not fallback:
                raise
            self._fallen_back(index, f"{ep}: {exc}; the texture's fallback source is used")
            return None

    def _fallen_back(self, index: int, warning: str) -> None:
        if index not in self.replaced:
            self.replaced.add(index)
            self.warnings.append(warning)

    def check_image(self, index: int) -> None:
        """inspect's pass over images[]: a KTX2 image that every texture using it can
        replace by a fallback is a warning, not a refusal."""
        try:
            self.image(index)
        except GltfError as exc:
            users = [t for t in array(self.doc, "textures", "") if _basisu_source(t) == index]
            if not users or any("source" not in t for t in users):
                raise
            self._fallen_back(index, f"{exc}; its textures' fallback sources are used")

    def _sampler(self, tex: Obj, where: str) -> Sampler:
        if "sampler" not in tex:
            return Sampler()
        s_i = as_index(
            tex["sampler"], len(array(self.doc, "samplers", "")), f"{where}.sampler", "samplers"
        )
        sp = f"samplers[{s_i}]"
        s = item(self.doc, "samplers", s_i, sp)
        values = {}
        for key, allowed, default in (
            ("magFilter", MAG, LINEAR),
            ("minFilter", MIN, LINEAR_MIPMAP_LINEAR),
            ("wrapS", WRAP, REPEAT),
            ("wrapT", WRAP, REPEAT),
        ):
            v = integer(s, key, sp, default=default)
            if v not in allowed:
                raise GltfError(f"{sp}.{key}", f"{v} is not one of {allowed}")
            values[key] = v
        return Sampler(values["magFilter"], values["minFilter"], values["wrapS"], values["wrapT"])


def _basisu_source(texture: Any) -> Any:
    ext = texture.get("extensions") if isinstance(texture, dict) else None
    basisu = ext.get("KHR_texture_basisu") if isinstance(ext, dict) else None
    return basisu.get("source") if isinstance(basisu, dict) else None
