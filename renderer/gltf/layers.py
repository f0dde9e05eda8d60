"""The KHR_materials_* layers of a material (ior, specular, clearcoat, sheen, transmission,
volume) into `Layers`, each factor checked against its schema's range."""

from __future__ import annotations

from collections.abc import Callable

from .jsonpath import Obj, extension, number, numbers
from .model import GltfError, Layers, TextureRef

# (parent, key, path) -> the texture's reference, None when absent (Materials._texture).
TextureReader = Callable[[Obj, str, str], "TextureRef | None"]


def read_layers(m: Obj, where: str, texture: TextureReader) -> Layers:
    fields: dict[str, object] = {}

    def ext(name: str) -> tuple[Obj, str] | None:
        e = extension(m, f"KHR_materials_{name}", where)
        return None if e is None else (e, f"{where}.extensions.KHR_materials_{name}")

    if (e := ext("ior")) is not None:
        ior = number(e[0], "ior", e[1], 1.5, 0.0)
        if 0.0 < ior < 1.0:  # the schema: at least 1, or exactly 0 (F0 = 1)
            raise GltfError(f"{e[1]}.ior", "must be 0 or at least 1")
        fields["ior"] = ior
    if (e := ext("specular")) is not None:
        fields["specular"] = number(e[0], "specularFactor", e[1], 1.0, 0.0, 1.0)
        fields["specular_texture"] = texture(e[0], "specularTexture", e[1])
        fields["specular_color"] = numbers(e[0], "specularColorFactor", e[1], (1.0,) * 3, 0.0)
        fields["specular_color_texture"] = texture(e[0], "specularColorTexture", e[1])
    if (e := ext("clearcoat")) is not None:
        fields["clearcoat"] = number(e[0], "clearcoatFactor", e[1], 0.0, 0.0, 1.0)
        fields["clearcoat_texture"] = texture(e[0], "clearcoatTexture", e[1])
        fields["clearcoat_roughness"] = number(
            e[0], "clearcoatRoughnessFactor", e[1], 0.0, 0.0, 1.0
        )
        fields["clearcoat_roughness_texture"] = texture(e[0], "clearcoatRoughnessTexture", e[1])
        fields["clearcoat_normal_texture"] = texture(e[0], "clearcoatNormalTexture", e[1])
        info = e[0].get("clearcoatNormalTexture")
        if isinstance(info, dict):
            fields["clearcoat_normal_scale"] = number(
                info, "scale", f"{e[1]}.clearcoatNormalTexture", 1.0
            )
    if (e := ext("sheen")) is not None:
        fields["sheen_color"] = numbers(e[0], "sheenColorFactor", e[1], (0.0,) * 3, 0.0, 1.0)
        fields["sheen_color_texture"] = texture(e[0], "sheenColorTexture", e[1])
        fields["sheen_roughness"] = number(e[0], "sheenRoughnessFactor", e[1], 0.0, 0.0, 1.0)
        fields["sheen_roughness_texture"] = texture(e[0], "sheenRoughnessTexture", e[1])
    if (e := ext("transmission")) is not None:
        fields["transmission"] = number(e[0], "transmissionFactor", e[1], 0.0, 0.0, 1.0)
        fields["transmission_texture"] = texture(e[0], "transmissionTexture", e[1])
    if (e := ext("volume")) is not None:
        fields["thickness"] = number(e[0], "thicknessFactor", e[1], 0.0, 0.0)
        fields["thickness_texture"] = texture(e[0], "thicknessTexture", e[1])
        if "attenuationDistance" in e[0]:  # absent: infinite, no absorption
            distance = number(e[0], "attenuationDistance", e[1], 1.0, 0.0)
            if distance == 0.0:
                raise GltfError(f"{e[1]}.attenuationDistance", "must be greater than 0")
            fields["attenuation_distance"] = distance
        fields["attenuation_color"] = numbers(e[0], "attenuationColor", e[1], (1.0,) * 3, 0.0, 1.0)
    return Layers(**fields)  # type: ignore[arg-type]
