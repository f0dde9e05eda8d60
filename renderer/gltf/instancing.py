"""EXT_mesh_gpu_instancing: one node drawing its mesh many times, each instance with its own
translation, rotation and scale (applied before the node's world matrix)."""

from __future__ import annotations

import numpy as np

from .accessors import Accessors
from .jsonpath import Obj, extension
from .model import GltfError

EXT = "EXT_mesh_gpu_instancing"
ATTRIBUTES = {"TRANSLATION": "VEC3", "ROTATION": "VEC4", "SCALE": "VEC3"}


def _attributes(node: Obj, n: int) -> dict[str, object] | None:
    ext = extension(node, EXT, f"nodes[{n}]")
    if ext is None:
        return None
    attrs = ext.get("attributes")
    path = f"nodes[{n}].extensions.{EXT}.attributes"
    if not isinstance(attrs, dict) or not attrs:
        raise GltfError(path, "must be an object naming TRANSLATION, ROTATION or SCALE")
    return {k: v for k, v in attrs.items() if k in ATTRIBUTES}


def instance_count(acc: Accessors, node: Obj, n: int) -> int:
    """How many times the node draws its mesh (1 without the extension), from the accessors'
    counts alone, which must agree."""
    attrs = _attributes(node, n)
    if attrs is None:
        return 1
    path = f"nodes[{n}].extensions.{EXT}.attributes"
    counts = set()
    for name, ref in attrs.items():
        _, _, count, kind = acc.header(ref, f"{path}.{name}")
        if kind != ATTRIBUTES[name]:
            raise GltfError(f"{path}.{name}", f"must be {ATTRIBUTES[name]}, not {kind}")
        counts.add(count)
    if len(counts) > 1:
        raise GltfError(path, f"the attributes have different counts {sorted(counts)}")
    return counts.pop() if counts else 1


def instance_matrices(acc: Accessors, node: Obj, n: int) -> np.ndarray | None:
    """(N, 4, 4) local instance matrices T * R * S, or None without the extension."""
    attrs = _attributes(node, n)
    if attrs is None:
        return None
    count = instance_count(acc, node, n)
    path = f"nodes[{n}].extensions.{EXT}.attributes"
    t = np.zeros((count, 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (count, 1))
    s = np.ones((count, 3))
    for name, ref in attrs.items():
        value = acc.read(ref, f"{path}.{name}").astype(np.float64)
        if name == "TRANSLATION":
            t = value
        elif name == "ROTATION":
            q = value
        else:
            s = value
    norm = np.linalg.norm(q, axis=1)
    if np.any(norm < 1e-6):
        raise GltfError(f"{path}.ROTATION", "holds a zero quaternion")
    x, y, z, w = (q / norm[:, None]).T
    r = np.empty((count, 3, 3))
    r[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1)
    r[:, 1] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1)
    r[:, 2] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1)
    out = np.tile(np.eye(4), (count, 1, 1))
    out[:, :3, :3] = r * s[:, None, :]
    out[:, :3, 3] = t
    return out
