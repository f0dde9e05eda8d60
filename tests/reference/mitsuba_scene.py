"""The scene of a cubeprobe request (its JSON, as a client writes it) as a Mitsuba 3 scene dict.

Written from the README ("The request", "Shading"), never from renderer/: spheres are
Mitsuba's analytic spheres (the service tessellates them: give the request enough
`segments`), boxes are `cube`s, planes `rectangle`s, meshes triangle meshes (flat-shaded
without normals). Every material is the service's BRDF (`cubeprobe_gltf`, brdf.py).
Lights: directional and point lights (without `range`) become Mitsuba's own emitters for the
path tracer; the noise-free direct reference (direct.py) evaluates every light itself, spot
lights and ranges included. A `color` background is a `constant` emitter.
"""

from __future__ import annotations

from typing import Any

import mitsuba as mi
import numpy as np

import tests.reference.brdf  # noqa: F401  (registers cubeprobe_gltf)

MATERIAL = {"color": [0.8, 0.8, 0.8], "emissive": [0, 0, 0], "roughness": 0.5, "metallic": 0.0}


def material(obj: dict) -> dict:
    return {**MATERIAL, **obj.get("material", {})}


def quat_matrix(q: list[float]) -> np.ndarray:
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def plane_axes(normal: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """README: width along u = normalize(Y x n) (+X when n is parallel to Y), height along
    v = n x u."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    u = np.cross([0.0, 1.0, 0.0], n)
    u = np.array([1.0, 0.0, 0.0]) if np.linalg.norm(u) < 1e-9 else u / np.linalg.norm(u)
    return u, np.cross(n, u), n


def _affine(m3: np.ndarray, t: np.ndarray) -> mi.ScalarTransform4f:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = m3, t
    return mi.ScalarTransform4f(m.tolist())


def bsdf(mat: dict) -> dict:
    return {
        "type": "cubeprobe_gltf",
        "base_color": mi.ScalarColor3f(*map(float, mat["color"])),
        "roughness": float(mat["roughness"]),
        "metallic": float(mat["metallic"]),
    }


def _mesh(obj: dict, key: str) -> mi.Mesh:
    pos = np.asarray(obj["positions"], np.float32)
    idx = np.asarray(obj["indices"], np.uint32)
    normals = obj.get("normals")
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf(material(obj)))
    mesh = mi.Mesh(key, len(pos), len(idx), props=props, has_vertex_normals=normals is not None)
    params = mi.traverse(mesh)
    params["vertex_positions"] = pos.ravel().tolist()
    params["faces"] = idx.ravel().tolist()
    if normals is not None:
        nrm = np.asarray(normals, np.float64)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        params["vertex_normals"] = nrm.astype(np.float32).ravel().tolist()
    params.update()
    return mesh


def shape(obj: dict, key: str) -> Any:
    mat = material(obj)
    t = obj["type"]
    if t == "mesh":
        return _mesh(obj, key)
    if t == "sphere":
        out: dict = {"type": "sphere", "center": obj["center"], "radius": obj.get("radius", 1.0)}
    elif t == "box":
        r = quat_matrix(obj.get("rotation", [0, 0, 0, 1]))
        half = np.diag(np.asarray(obj.get("size", [1, 1, 1]), float) / 2)
        out = {"type": "cube", "to_world": _affine(r @ half, np.asarray(obj["center"], float))}
    elif t == "plane":
        u, v, n = plane_axes(obj.get("normal", [0, 1, 0]))
        w, h = obj.get("size", [10, 10])
        m3 = np.stack([u * w / 2, v * h / 2, n], axis=1)
        out = {"type": "rectangle", "to_world": _affine(m3, np.asarray(obj["center"], float))}
    else:
        raise ValueError(f"no reference for object type {t!r}")
    out["id"] = key
    out["bsdf"] = bsdf(mat)
    if any(mat["emissive"]):  # Mitsuba's area lights are one-sided (the service's two-sided)
        out["emitter"] = {"type": "area", "radiance": _rgb(mat["emissive"])}
    return out


def _rgb(c: list[float], scale: float = 1.0) -> dict:
    return {"type": "rgb", "value": [float(x) * scale for x in c]}


def emitter(light: dict) -> dict:
    """A request light as Mitsuba's emitter (the path tracer's; direct.py does its own)."""
    color, intensity = light.get("color", [1, 1, 1]), float(light.get("intensity", 1.0))
    if light["type"] == "directional":
        d = np.asarray(light["direction"], float)
        return {
            "type": "directional",
            "direction": (d / np.linalg.norm(d)).tolist(),
            "irradiance": _rgb(color, intensity),
        }
    if light["type"] == "point" and light.get("range") is None:
        return {"type": "point", "position": light["position"], "intensity": _rgb(color, intensity)}
    raise ValueError("the path-traced reference takes directional and unranged point lights")


def scene_dict(req: dict, *, lights: bool = True, sky: bool = True) -> dict:
    """Mitsuba's dict of the request's scene; `lights`/`sky` keep its lights/background."""
    scene = req["scene"]
    out: dict = {"type": "scene"}
    for k, obj in enumerate(scene.get("objects", [])):
        out[f"obj{k}"] = shape(obj, f"obj{k}")
    if lights:
        for k, light in enumerate(scene.get("lights", [])):
            out[f"light{k}"] = emitter(light)
    bg = scene.get("background", {"type": "color", "color": [0.5, 0.7, 1.0]})
    if sky and bg["type"] == "color":
        scale = float(scene.get("sky_light", 1.0))
        if any(bg["color"]) and scale > 0:
            out["sky"] = {"type": "constant", "radiance": _rgb(bg["color"], scale)}
    elif sky:
        raise ValueError("the reference takes a colour background only")
    return out


def load(req: dict, **kw: bool) -> mi.Scene:
    # optimize=False: no merging of meshes that share a BSDF (each hit names its object)
    return mi.load_dict(scene_dict(req, **kw), optimize=False)


def object_index(si: mi.SurfaceInteraction3f) -> int:
    """Which request object a hit is on (-1: none)."""
    if not si.is_valid():
        return -1
    return int(si.shape.id().removeprefix("obj"))
