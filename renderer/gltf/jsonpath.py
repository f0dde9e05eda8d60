"""Typed reads of the untrusted glTF JSON, each failure a GltfError naming the JSON path.

Hand-written rather than a JSON-Schema validator: the messages must name the exact path
(`meshes[2].primitives[0].indices`) and the checks run lazily, only on what a scene uses.
"""

from __future__ import annotations

import math
from typing import Any

from .model import GltfError

Obj = dict[str, Any]


def obj(value: Any, path: str) -> Obj:
    if not isinstance(value, dict):
        raise GltfError(path, "must be a JSON object")
    return value


def opt_obj(parent: Obj, key: str, path: str) -> Obj:
    return obj(parent[key], f"{path}.{key}") if key in parent else {}


def array(parent: Obj, key: str, path: str) -> list[Any]:
    """A top-level (or nested) array, empty when absent."""
    value = parent.get(key, [])
    if not isinstance(value, list):
        raise GltfError(f"{path}.{key}" if path else key, "must be an array")
    return value


def item(doc: Obj, key: str, index: Any, path: str) -> Obj:
    """`doc[key][index]` where `index` came from the file at `path`."""
    items = array(doc, key, "")
    i = as_index(index, len(items), path, key)
    return obj(items[i], f"{key}[{i}]")


def as_index(value: Any, count: int, path: str, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise GltfError(path, f"must be an integer index into {what}")
    if not 0 <= value < count:
        raise GltfError(path, f"index {value} is out of range: {what} has {count} entries")
    return value


def integer(parent: Obj, key: str, path: str, default: int | None = None, lo: int = 0) -> int:
    value = parent.get(key, default)
    where = f"{path}.{key}"
    if value is None:
        raise GltfError(where, "is required")
    if isinstance(value, bool) or not isinstance(value, int):
        raise GltfError(where, "must be an integer")
    if value < lo:
        raise GltfError(where, f"must be at least {lo}")
    return value


def number(
    parent: Obj,
    key: str,
    path: str,
    default: float,
    lo: float = -math.inf,
    hi: float = math.inf,
) -> float:
    value = parent.get(key, default)
    where = f"{path}.{key}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise GltfError(where, "must be a number")
    f = float(value)
    if not math.isfinite(f) or not lo <= f <= hi:
        raise GltfError(where, f"must be a finite number in [{lo}, {hi}]")
    return f


def numbers(
    parent: Obj,
    key: str,
    path: str,
    default: tuple[float, ...],
    lo: float = -math.inf,
    hi: float = math.inf,
) -> tuple[float, ...]:
    value = parent.get(key)
    where = f"{path}.{key}"
    if value is None:
        return default
    if not isinstance(value, list) or len(value) != len(default):
        raise GltfError(where, f"must be an array of {len(default)} numbers")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise GltfError(f"{where}[{i}]", "must be a number")
        f = float(v)
        if not math.isfinite(f) or not lo <= f <= hi:
            raise GltfError(f"{where}[{i}]", f"must be a finite number in [{lo}, {hi}]")
        out.append(f)
    return tuple(out)


def string(parent: Obj, key: str, path: str, default: str | None = None) -> str:
    value = parent.get(key, default)
    if not isinstance(value, str):
        raise GltfError(f"{path}.{key}", "must be a string")
    return value


def boolean(parent: Obj, key: str, path: str, default: bool) -> bool:
    value = parent.get(key, default)
    if not isinstance(value, bool):
        raise GltfError(f"{path}.{key}", "must be true or false")
    return value


def extension(parent: Obj, name: str, path: str) -> Obj | None:
    """`parent.extensions[name]` as an object, None when absent."""
    exts = opt_obj(parent, "extensions", path)
    if name not in exts:
        return None
    return obj(exts[name], f"{path}.extensions.{name}")
