"""Primitives: local geometry (attributes, morph targets, triangulated indices) and its
baking into world space for one node instance."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import draco
from .accessors import Accessors
from .jsonpath import Obj, array, extension, integer, obj
from .model import GltfError

TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = 4, 5, 6
SHAPES = {
    "POSITION": ("VEC3",),
    "NORMAL": ("VEC3",),
    "TANGENT": ("VEC4",),
    "TEXCOORD_0": ("VEC2",),
    "TEXCOORD_1": ("VEC2",),
    "COLOR_0": ("VEC3", "VEC4"),
}
MORPHED = ("POSITION", "NORMAL", "TANGENT")


@dataclass
class Geometry:
    positions: np.ndarray  # (V, 3) float32
    tris: np.ndarray  # (T, 3) uint32, counter-clockwise in local space
    normals: np.ndarray | None = None
    tangents: np.ndarray | None = None
    uv0: np.ndarray | None = None
    uv1: np.ndarray | None = None
    colors: np.ndarray | None = None  # (V, 4)


def mode_of(prim: Obj, where: str) -> int:
    mode = integer(prim, "mode", where, default=TRIANGLES)
    if mode > 6:
        raise GltfError(f"{where}.mode", f"unknown primitive mode {mode}")
    return mode


def triangle_count(acc: Accessors, prim: Obj, where: str) -> int:
    """Triangles from accessor counts alone (nothing is read), for the limit check."""
    mode = mode_of(prim, where)
    if mode < TRIANGLES:
        return 0
    attrs = obj(prim.get("attributes"), f"{where}.attributes")
    if "POSITION" not in attrs:
        raise GltfError(f"{where}.attributes", "POSITION is required")
    ref, path = (
        (prim["indices"], f"{where}.indices")
        if "indices" in prim
        else (attrs["POSITION"], f"{where}.attributes.POSITION")
    )
    n = acc.header(ref, path)[2]
    return n // 3 if mode == TRIANGLES else max(n - 2, 0)


def triangulate(idx: np.ndarray, mode: int) -> np.ndarray:
    """(T, 3) triangles with glTF's vertex order: strips alternate (i, i+1, i+2) and
    (i, i+2, i+1); fans are (i+1, i+2, 0)."""
    if mode == TRIANGLES:
        return idx[: len(idx) // 3 * 3].reshape(-1, 3)
    n = len(idx) - 2
    if n <= 0:
        return np.zeros((0, 3), np.uint32)
    i = np.arange(n)
    if mode == TRIANGLE_STRIP:
        odd = i % 2
        return np.stack([idx[i], idx[i + 1 + odd], idx[i + 2 - odd]], axis=1)
    return np.stack([idx[i + 1], idx[i + 2], np.full(n, idx[0])], axis=1)


def _check_shape(acc: Accessors, name: str, ref: Any, path: str) -> None:
    kind = acc.header(ref, path)[3]
    if name in SHAPES and kind not in SHAPES[name]:
        raise GltfError(path, f"{name} must be {' or '.join(SHAPES[name])}, not {kind}")


def load(acc: Accessors, prim: Obj, where: str, weights: list[float]) -> Geometry:
    attrs = obj(prim.get("attributes"), f"{where}.attributes")
    mode = mode_of(prim, where)
    data: dict[str, np.ndarray] = {}
    dr = extension(prim, draco.EXT, where)
    if dr is not None:
        normalized = {}
        for name, ref in attrs.items():
            _, a_json, _, _ = acc.header(ref, f"{where}.attributes.{name}")
            normalized[name] = bool(a_json.get("normalized", False))
        data, idx = draco.decode(acc, dr, where, normalized)
        if mode != TRIANGLES:
            raise GltfError(f"{where}.mode", "Draco primitives must be TRIANGLES")
        # The triangle limit was checked on the accessors' counts: the decoded data must
        # agree with them (and so cannot be bigger than what was counted).
        counted = [
            ("POSITION", f"{where}.attributes.POSITION", attrs["POSITION"], len(data["POSITION"]))
        ]
        if "indices" in prim:
            counted.append(("indices", f"{where}.indices", prim["indices"], len(idx)))
        for what, path, ref, got in counted:
            if acc.header(ref, path)[2] != got:
                raise GltfError(path, f"the Draco data holds {got} {what} values, not its count")
        for name in data:
            if name in SHAPES and name in attrs:
                want = {"VEC2": 2, "VEC3": 3, "VEC4": 4}
                widths = [want[k] for k in SHAPES[name]]
                if data[name].shape[1] not in widths:
                    raise GltfError(
                        f"{where}.extensions.{draco.EXT}.attributes.{name}",
                        f"has {data[name].shape[1]} components, not {widths}",
                    )
    else:
        for name, ref in attrs.items():
            if name in SHAPES:
                _check_shape(acc, name, ref, f"{where}.attributes.{name}")
                data[name] = acc.read(ref, f"{where}.attributes.{name}")
        if "POSITION" not in data:
            raise GltfError(f"{where}.attributes", "POSITION is required")
        n = len(data["POSITION"])
        for name, arr in data.items():
            if len(arr) != n:
                raise GltfError(f"{where}.attributes.{name}", f"count {len(arr)} != POSITION's {n}")
        if "indices" in prim:
            idx = acc.indices(prim["indices"], f"{where}.indices", n)
        else:
            idx = np.arange(n, dtype=np.uint32)
    _apply_morphs(acc, prim, where, weights, data)
    return Geometry(
        positions=data["POSITION"],
        tris=triangulate(idx, mode).astype(np.uint32),
        normals=data.get("NORMAL"),
        tangents=data.get("TANGENT"),
        uv0=data.get("TEXCOORD_0"),
        uv1=data.get("TEXCOORD_1"),
        colors=_rgba(data["COLOR_0"]) if "COLOR_0" in data else None,
    )


def _rgba(c: np.ndarray) -> np.ndarray:
    if c.shape[1] == 4:
        return c.astype(np.float32)
    return np.concatenate([c, np.ones((len(c), 1), np.float32)], axis=1)


def _apply_morphs(
    acc: Accessors, prim: Obj, where: str, weights: list[float], data: dict[str, np.ndarray]
) -> None:
    """Morph targets at the default weights (node.weights, else mesh.weights, else 0)."""
    targets = array(prim, "targets", where)
    for t, (raw, w) in enumerate(zip(targets, weights, strict=False)):
        if w == 0.0:
            continue
        target = obj(raw, f"{where}.targets[{t}]")
        for name in MORPHED:
            if name in target and name in data:
                path = f"{where}.targets[{t}].{name}"
                delta = acc.read(target[name], path)
                base = data[name]
                k = min(base.shape[1], delta.shape[1], 3)
                if len(delta) != len(base):
                    raise GltfError(path, f"count {len(delta)} != the attribute's {len(base)}")
                out = base.copy()
                out[:, :k] += np.float32(w) * delta[:, :k]
                data[name] = out
