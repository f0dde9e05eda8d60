"""KHR_draco_mesh_compression primitives, decoded with DracoPy (Google's Draco decoder)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .accessors import Accessors, normalize_ints
from .jsonpath import Obj, obj
from .model import GltfError

EXT = "KHR_draco_mesh_compression"


def decode(
    acc: Accessors, ext: Obj, where: str, normalized: dict[str, bool]
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The primitive's attributes by glTF name (float32, (V, k)) and its triangle indices;
    `normalized` says which integer attributes the file's accessors mark normalized."""
    import DracoPy  # late: only files that use the extension load the decoder

    path = f"{where}.extensions.{EXT}"
    data, _ = acc.view(ext.get("bufferView"), f"{path}.bufferView")
    ids = obj(ext.get("attributes"), f"{path}.attributes")
    try:
        mesh = DracoPy.decode(bytes(data))
        faces = np.asarray(mesh.faces)
        found = {name: mesh.get_attribute_by_unique_id(uid) for name, uid in ids.items()}
    except Exception as exc:  # the decoder's own errors: corrupt stream
        raise GltfError(path, f"Draco data does not decode ({exc})") from None
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise GltfError(path, "Draco data is not a triangle mesh")
    attrs: dict[str, np.ndarray] = {}
    for name, raw in found.items():
        if raw is None:
            raise GltfError(f"{path}.attributes.{name}", "no Draco attribute with this id")
        attrs[name] = _as_float(raw, name, normalized.get(name, False), where)
    if "POSITION" not in attrs:
        raise GltfError(f"{path}.attributes", "must include POSITION")
    n = len(attrs["POSITION"])
    for name, arr in attrs.items():
        if len(arr) != n:
            raise GltfError(f"{path}.attributes.{name}", f"has {len(arr)} values, not {n}")
    idx = faces.astype(np.int64).ravel()
    if idx.min() < 0 or idx.max() >= n:
        raise GltfError(path, f"Draco face index out of range (vertex count {n})")
    return attrs, idx.astype(np.uint32)


def _as_float(raw: dict[str, Any], name: str, normalized: bool, where: str) -> np.ndarray:
    arr = np.asarray(raw["data"])
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.dtype.kind in "iu":
        return normalize_ints(arr) if normalized else arr.astype(np.float32)
    out = arr.astype(np.float32)
    if not np.all(np.isfinite(out)):
        raise GltfError(f"{where}.extensions.{EXT}", f"{name} holds NaN or infinite values")
    return out
