"""The node hierarchy: local matrices (TRS or matrix), cycle and shared-child refusal, and
the world matrix of every node a scene reaches."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jsonpath import Obj, array, as_index, item, numbers, obj
from .model import GltfError


@dataclass(frozen=True)
class Placed:
    node: int
    world: np.ndarray  # (4, 4) float64


def local_matrix(node: Obj, where: str) -> np.ndarray:
    if "matrix" in node:
        if any(k in node for k in ("translation", "rotation", "scale")):
            raise GltfError(where, "has both matrix and translation/rotation/scale")
        m = numbers(node, "matrix", where, (0.0,) * 16)
        out = np.array(m, np.float64).reshape(4, 4).T  # stored column-major
        if not np.allclose(out[3], (0, 0, 0, 1)):
            raise GltfError(f"{where}.matrix", "must be affine (last row 0, 0, 0, 1)")
        return out
    t = numbers(node, "translation", where, (0.0, 0.0, 0.0))
    x, y, z, w = numbers(node, "rotation", where, (0.0, 0.0, 0.0, 1.0))
    s = numbers(node, "scale", where, (1.0, 1.0, 1.0))
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-6:
        raise GltfError(f"{where}.rotation", "must be a unit quaternion")
    x, y, z, w = x / n, y / n, z / n, w / n
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    out = np.eye(4)
    out[:3, :3] = r * np.array(s)[None, :]  # T * R * S
    out[:3, 3] = t
    return out


def children(doc: Obj, i: int) -> list[int]:
    where = f"nodes[{i}]"
    node = obj(doc["nodes"][i], where)
    out = []
    for k, c in enumerate(array(node, "children", where)):
        out.append(as_index(c, len(doc["nodes"]), f"{where}.children[{k}]", "nodes"))
    return out


def check_hierarchy(doc: Obj) -> list[int | None]:
    """Every node's parent; refuses cycles and nodes with two parents (the spec's disjoint
    trees: a shared child would also let a small file multiply instances exponentially)."""
    nodes = array(doc, "nodes", "")
    parent: list[int | None] = [None] * len(nodes)
    for i in range(len(nodes)):
        for k, c in enumerate(children(doc, i)):
            if c == i or parent[c] is not None:
                raise GltfError(f"nodes[{i}].children[{k}]", f"nodes[{c}] already has a parent")
            parent[c] = i
    # With at most one parent each, a cycle is a loop of parents that never reaches a root.
    state = [0] * len(nodes)  # 0 unseen, 1 on the current walk, 2 reaches a root
    for start in range(len(nodes)):
        walk: list[int] = []
        j: int | None = start
        while j is not None and state[j] == 0:
            state[j] = 1
            walk.append(j)
            j = parent[j]
        if j is not None and state[j] == 1:
            raise GltfError(f"nodes[{j}]", "is part of a cycle in the node hierarchy")
        for w in walk:
            state[w] = 2
    return parent


def scene_index(doc: Obj, scene: int | None) -> int:
    scenes = array(doc, "scenes", "")
    if scene is None:
        if "scene" in doc:
            return as_index(doc["scene"], len(scenes), "scene", "scenes")
        if not scenes:
            raise GltfError("scenes", "the file has no scene")
        return 0
    if not 0 <= scene < len(scenes):
        raise GltfError("scene", f"scene {scene} does not exist (the file has {len(scenes)})")
    return scene


def reached(doc: Obj, scene: int) -> tuple[list[int], list[int | None]]:
    """Every node the scene reaches, parents before children, and every node's parent: the
    walk alone, so what the scene will cost can be counted before any matrix is built."""
    parent = check_hierarchy(doc)
    where = f"scenes[{scene}]"
    sc = item(doc, "scenes", scene, "scene")
    roots = []
    for k, r in enumerate(array(sc, "nodes", where)):
        n = as_index(r, len(doc.get("nodes", [])), f"{where}.nodes[{k}]", "nodes")
        if parent[n] is not None:
            raise GltfError(f"{where}.nodes[{k}]", f"nodes[{n}] is not a root node")
        roots.append(n)
    order: list[int] = []
    stack = list(reversed(roots))
    seen: set[int] = set()
    while stack:
        n = stack.pop()
        if n in seen:
            raise GltfError(f"{where}.nodes", f"nodes[{n}] is listed twice")
        seen.add(n)
        order.append(n)
        stack.extend(reversed(children(doc, n)))
    return order, parent


def place(doc: Obj, order: list[int], parent: list[int | None]) -> list[Placed]:
    """The world matrix of every node in `order` (parents first, as `reached` gives it)."""
    out: list[Placed] = []
    worlds: dict[int, np.ndarray] = {}
    for n in order:
        up = parent[n]
        local = local_matrix(obj(doc["nodes"][n], f"nodes[{n}]"), f"nodes[{n}]")
        with np.errstate(over="ignore", invalid="ignore"):  # checked just below
            world = local if up is None else worlds[up] @ local
        if not np.isfinite(world).all():
            # Deep chains overflow to inf and then NaN (inf x 0), which would draw nothing.
            raise GltfError(
                f"nodes[{n}]", "its world matrix is not finite (the node transforms overflow)"
            )
        worlds[n] = world
        out.append(Placed(n, world))
    return out
