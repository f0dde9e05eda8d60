"""KHR_lights_punctual: lights placed by their node (position, direction = the node's -Z)."""

from __future__ import annotations

import math

import numpy as np

from .jsonpath import Obj, array, as_index, extension, number, numbers, obj, opt_obj, string
from .model import GltfError, LightData

EXT = "KHR_lights_punctual"


def file_lights(doc: Obj) -> list[Obj]:
    ext = extension(doc, EXT, "")
    return [] if ext is None else array(ext, "lights", f"extensions.{EXT}")


def node_light(doc: Obj, node: Obj, n: int, world: np.ndarray) -> LightData | None:
    ext = extension(node, EXT, f"nodes[{n}]")
    if ext is None:
        return None
    lights = file_lights(doc)
    i = as_index(ext.get("light"), len(lights), f"nodes[{n}].extensions.{EXT}.light", "lights")
    where = f"extensions.{EXT}.lights[{i}]"
    light = obj(lights[i], where)
    kind = string(light, "type", where)
    if kind not in ("directional", "point", "spot"):
        raise GltfError(f"{where}.type", f"unknown light type {kind!r}")
    r, g, b = numbers(light, "color", where, (1.0, 1.0, 1.0), 0.0)
    rng = light.get("range")
    if rng is not None:
        rng = number(light, "range", where, 0.0, 0.0)
        if rng <= 0:
            raise GltfError(f"{where}.range", "must be greater than 0")
    inner, outer = 0.0, math.pi / 4
    if kind == "spot":
        spot = opt_obj(light, "spot", where)
        inner = number(spot, "innerConeAngle", f"{where}.spot", 0.0, 0.0, math.pi / 2)
        outer = number(spot, "outerConeAngle", f"{where}.spot", math.pi / 4, 0.0, math.pi / 2)
        if not inner < outer:
            raise GltfError(f"{where}.spot", "innerConeAngle must be less than outerConeAngle")
    d = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
    length = float(np.linalg.norm(d))
    if kind != "point" and not length > 1e-12:
        raise GltfError(f"nodes[{n}]", "a light's node is scaled to nothing: no direction")
    dx, dy, dz = (d / length) if length > 1e-12 else (0.0, 0.0, -1.0)
    px, py, pz = world[:3, 3]
    return LightData(
        type=kind,  # type: ignore[arg-type]
        color=(r, g, b),
        intensity=number(light, "intensity", where, 1.0, 0.0),
        position=(float(px), float(py), float(pz)),
        direction=(float(dx), float(dy), float(dz)),
        range=rng,
        inner_cone_angle=inner,
        outer_cone_angle=outer,
    )
