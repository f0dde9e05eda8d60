"""glTF 2.0 import: an untrusted GLB or glTF file in, an `ImportedScene` out (model.py).

The interface, kept small on purpose:
- `import_gltf(data, scene=None, limits=None, resolve=None) -> ImportedScene`
- `inspect_gltf(data, limits=None) -> SceneInfo` validates the whole file (every scene).
Both raise `GltfError(path, message)` naming the JSON path of what they refuse.
"""

from .importer import import_gltf, inspect_gltf
from .model import (
    DrawItem,
    GltfError,
    ImportedScene,
    LightData,
    MaterialData,
    Sampler,
    SceneInfo,
    TextureRef,
)

__all__ = [
    "DrawItem",
    "GltfError",
    "ImportedScene",
    "LightData",
    "MaterialData",
    "Sampler",
    "SceneInfo",
    "TextureRef",
    "import_gltf",
    "inspect_gltf",
]
