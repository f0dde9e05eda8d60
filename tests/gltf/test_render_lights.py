"""The same scene as request objects and as glTF, with its lights in the request or in the
file (KHR_lights_punctual), renders the same bytes; `gltf.lights: false` drops the file's
lights; the spot cone follows KHR_lights_punctual's smooth falloff."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from renderer.validate import field_path, validate_request
from tests.gltf.builder import GltfBuilder
from tests.gltf.render_probe import MemoryScenes, render
from tests.readers import levels_from_output

# Axis-aligned quads (exact normals), positions that float32 holds exactly.
QUADS: list[dict[str, Any]] = [
    {  # a wall at z = -3 facing +Z
        "positions": [[-1.5, -1, -3], [1.5, -1, -3], [1.5, 1.25, -3], [-1.5, 1.25, -3]],
        "normal": [0, 0, 1],
        "material": {"color": [0.8, 0.3, 0.2], "roughness": 0.35, "metallic": 0.0},
    },
    {  # a wall at x = 2.5 facing -X
        "positions": [[2.5, -1, -2], [2.5, -1, 2], [2.5, 1.5, 2], [2.5, 1.5, -2]],
        "normal": [-1, 0, 0],
        "material": {"color": [0.2, 0.7, 0.9], "roughness": 0.8, "metallic": 0.5},
    },
    {  # a floor at y = -1 facing +Y, with some glow
        "positions": [[-3, -1, 3], [3, -1, 3], [3, -1, -3], [-3, -1, -3]],
        "normal": [0, 1, 0],
        "material": {
            "color": [0.6, 0.6, 0.5],
            "roughness": 0.6,
            "metallic": 0.25,
            "emissive": [0.02, 0.01, 0.0],
        },
    },
]
# Lights with exact directions: KHR lights shine along their node's -Z (no rotation here).
LIGHTS: list[dict[str, Any]] = [
    {"type": "directional", "direction": [0, 0, -1], "color": [1, 0.9, 0.8], "intensity": 2.0},
    {"type": "point", "position": [1.0, 0.5, -1.5], "color": [0.5, 1, 0.5], "intensity": 3.0,
     "range": 6.0},
    {"type": "spot", "position": [-0.5, 0.25, -1.0], "direction": [0, 0, -1],
     "color": [1, 1, 1], "intensity": 4.0, "range": None, "inner_cone_angle": 0.25,
     "outer_cone_angle": 0.5},
]  # fmt: skip
SCENE = {"background": {"type": "color", "color": [0.1, 0.1, 0.2]}, "ambient": [0.05, 0.04, 0.03]}


def _request_objects() -> list[dict[str, Any]]:
    return [
        {
            "type": "mesh",
            "positions": q["positions"],
            "indices": [[0, 1, 2], [0, 2, 3]],
            "normals": [q["normal"]] * 4,
            "material": q["material"],
        }
        for q in QUADS
    ]


def _gltf(with_lights: bool, quads: list[dict[str, Any]] = QUADS) -> bytes:
    b = GltfBuilder()
    for q in quads:
        m = q["material"]
        mat = b.add_material(
            base_color=(*m["color"], 1.0),
            metallic=m["metallic"],
            roughness=m["roughness"],
            emissive=tuple(m.get("emissive", (0.0, 0.0, 0.0))),
            double_sided=True,  # request surfaces are two-sided
        )
        prim = b.primitive(
            np.array(q["positions"], np.float32),
            np.array([0, 1, 2, 0, 2, 3], np.uint32),
            normals=np.array([q["normal"]] * 4, np.float32),
            material=mat,
        )
        b.add_node(mesh=b.add_mesh([prim]), root=True)
    if with_lights:
        for light in LIGHTS:
            node = b.add_node(translation=tuple(light.get("position", (0, 0, 0))), root=True)
            extra = {}
            if light["type"] == "spot":
                extra = {
                    "inner_cone_angle": light["inner_cone_angle"],
                    "outer_cone_angle": light["outer_cone_angle"],
                }
            b.add_light(
                light["type"],
                node=node,
                color=tuple(light["color"]),
                intensity=light["intensity"],
                range=light.get("range"),
                **extra,
            )
    return b.glb()


def _png(scene: dict[str, Any], scenes: MemoryScenes | None = None, **fields: Any) -> bytes:
    body = {"size": 48, "position": [0.0, 0.0, 0.0], "scene": {**SCENE, **scene}, **fields}
    return render(body, scenes).data


def test_request_objects_and_gltf_render_the_same_bytes() -> None:
    scenes = MemoryScenes()
    plain = scenes.add(_gltf(with_lights=False))
    for fields in ({}, {"samples": 4}, {"format": "ktx2", "pixel": "rgba16f", "mipmaps": True}):
        want = _png({"objects": _request_objects(), "lights": LIGHTS}, **fields)
        got = _png({"gltf": plain, "lights": LIGHTS}, scenes, **fields)
        assert got == want


def test_file_lights_render_like_the_same_lights_in_the_request() -> None:
    scenes = MemoryScenes()
    lit, plain = scenes.add(_gltf(with_lights=True)), scenes.add(_gltf(with_lights=False))
    in_file = _png({"gltf": lit}, scenes)
    in_request = _png({"gltf": plain, "lights": LIGHTS}, scenes)
    assert in_file == in_request
    assert in_file == _png({"objects": _request_objects(), "lights": LIGHTS})
    # gltf.lights false drops them; the request's own lights still add.
    dropped = _png({"gltf": {"id": lit, "lights": False}}, scenes)
    assert dropped == _png({"gltf": plain}, scenes)
    assert dropped != in_file
    assert _png({"gltf": {"id": lit, "lights": False}, "lights": LIGHTS}, scenes) == in_file


def test_request_objects_add_to_the_file() -> None:
    scenes = MemoryScenes()
    first = scenes.add(_gltf(with_lights=False, quads=QUADS[:1]))
    got = _png({"gltf": first, "objects": _request_objects()[1:], "lights": LIGHTS}, scenes)
    assert got == _png({"objects": _request_objects(), "lights": LIGHTS})


def test_spot_cone_falloff() -> None:
    """On a floor seen from above, spot / point radiance (same position and intensity) is
    t^2 with t = saturate((cos(angle) - cos(outer)) / (cos(inner) - cos(outer)))."""
    light_pos = np.array([0.3, 2.0, -0.2])
    inner, outer = 0.3, 0.7
    floor = {"type": "plane", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [60, 60],
             "material": {"color": [0.7, 0.7, 0.7], "roughness": 0.7}}  # fmt: skip
    base = {"type": "point", "position": list(light_pos), "intensity": 5.0}
    spot = {**base, "type": "spot", "direction": [0, -1, 0], "inner_cone_angle": inner,
            "outer_cone_angle": outer}  # fmt: skip
    faces = {}
    for name, light in (("point", base), ("spot", spot)):
        body = {
            "size": 32,
            "position": [0.0, 1.0, 0.0],
            "format": "ktx2",
            "pixel": "rgba16f",
            # the lights alone: no sky light, no bounce off the floor
            "scene": {
                **SCENE,
                "ambient": [0, 0, 0],
                "sky_light": 0.0,
                "bounces": 0,
                "objects": [floor],
                "lights": [light],
            },
        }
        faces[name] = levels_from_output("ktx2", "", render(body).data)[0].astype(np.float64)
    # -Y face (3): texel (i, j) looks along (sc, -1, -tc); seam fov: sc = 2i/(N-1) - 1.
    n = 32
    c = 2 * np.arange(n) / (n - 1) - 1
    sc, tc = np.meshgrid(c, c)
    hit = np.stack([sc, np.zeros_like(sc), -tc], -1) + np.array([0.0, 0.0, 0.0])  # y = 0
    to_hit = hit - light_pos
    cos = -to_hit[..., 1] / np.linalg.norm(to_hit, axis=-1)
    t = np.clip((cos - np.cos(outer)) / (np.cos(inner) - np.cos(outer)), 0, 1)
    point, spot_f = faces["point"][3, ..., :3], faces["spot"][3, ..., :3]
    assert point.min() > 0.01
    ratio = spot_f / point
    assert np.abs(ratio - (t * t)[..., None]).max() < 0.01
    assert (t == 0).any() and (t == 1).any() and ((t > 0.2) & (t < 0.8)).any()


def test_spot_cone_angles_are_validated() -> None:
    spot = {"type": "spot", "position": [0, 1, 0], "inner_cone_angle": 0.5, "outer_cone_angle": 0.5}
    with pytest.raises(ValidationError) as err:
        validate_request({"scene": {"lights": [spot]}})
    assert [field_path(tuple(e["loc"])) for e in err.value.errors()] == [
        "scene.lights[0].inner_cone_angle"
    ]
    with pytest.raises(ValidationError) as err:
        validate_request({"scene": {"lights": [{**spot, "outer_cone_angle": 2.0}]}})
    assert field_path(tuple(err.value.errors()[0]["loc"])) == "scene.lights[0].outer_cone_angle"
