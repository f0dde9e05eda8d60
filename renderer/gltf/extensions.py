"""What the importer does with each extension: decode it, approximate it (with a warning),
or refuse a file that requires one it cannot honour."""

from __future__ import annotations

from .jsonpath import Obj, array
from .model import GltfError

SUPPORTED = frozenset(
    {
        "KHR_draco_mesh_compression",
        "EXT_meshopt_compression",
        "KHR_mesh_quantization",
        "KHR_texture_transform",
        "KHR_materials_unlit",
        "KHR_materials_emissive_strength",
        "KHR_lights_punctual",
        "EXT_texture_webp",
        "KHR_texture_basisu",  # KTX2 decoded (ktx2.py); a fallback source is used if it fails
        "EXT_mesh_gpu_instancing",
        "KHR_materials_variants",  # the request's scene.gltf.variant picks one
        "KHR_materials_ior",  # layers.py; drawn by the glTF program (docs/gltf.md)
        "KHR_materials_specular",
        "KHR_materials_clearcoat",
        "KHR_materials_sheen",
    }
)
APPROXIMATED = {
    "KHR_materials_transmission": "approximated: thin-walled, what is behind is seen straight "
    "through (no refraction, no roughness blur); punctual lights are not transmitted and the "
    "surface casts a full shadow",
    "KHR_materials_volume": "approximated: absorption over the thickness (times its texture, "
    "without the node's scale), no refraction",
    "KHR_materials_iridescence": "iridescence is ignored",
    "KHR_materials_anisotropy": "anisotropy is ignored: the lobe is isotropic",
    "KHR_materials_dispersion": "dispersion is ignored",
    "KHR_materials_diffuse_transmission": "diffuse transmission is ignored",
    "KHR_materials_pbrSpecularGlossiness": "specular-glossiness is ignored: the "
    "metallic-roughness fallback is used",
    "KHR_animation_pointer": "animations are ignored: the static pose is drawn",
    "KHR_xmp_json_ld": "metadata is ignored",
}


def check(doc: Obj) -> list[str]:
    """Refuses unknown required extensions; the warnings for ones only used."""
    used = array(doc, "extensionsUsed", "")
    required = array(doc, "extensionsRequired", "")
    for i, name in enumerate(required):
        if not isinstance(name, str):
            raise GltfError(f"extensionsRequired[{i}]", "must be a string")
        if name not in SUPPORTED:
            raise GltfError(
                f"extensionsRequired[{i}]", f"the file requires {name}, which is not supported"
            )
    warnings = []
    for i, name in enumerate(used):
        if not isinstance(name, str):
            raise GltfError(f"extensionsUsed[{i}]", "must be a string")
        if name in SUPPORTED:
            continue
        what = APPROXIMATED.get(name, "it is ignored")
        warnings.append(f"extension {name}: {what}")
    return warnings
