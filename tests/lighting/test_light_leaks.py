"""Issue 10, shadows: a probe inside a closed room with a bright sun outside reads only the
interior's ambient and emissive light: every texel is either a wall (ambient times albedo)
or the emissive ball (its emission plus ambient times its albedo). Without shadows the sun
shines through the walls, so the same check fails there. The room is request boxes, and
the same room as a glTF file with its own KHR_lights_punctual sun."""

from __future__ import annotations

import numpy as np
import pytest

from tests.gltf.builder import GltfBuilder
from tests.gltf.render_probe import MemoryScenes
from tests.lighting.geometry import srgb8
from tests.lighting.leak_scenes import wall_slabs
from tests.lighting.probe import faces, rgb

AMBIENT, ALBEDO, EMISSIVE = 0.04, 0.7, (0.6, 0.3, 0.1)
SUNS = [np.array([0.4, -1.0, 0.3]), np.array([-1.0, -0.35, 0.2]), np.array([0.2, -0.5, -1.0])]
ROOM = {"center": [0, 1.5, 0], "size": [6.0, 3.0, 5.0]}
WALL = 0.2  # walls with a thickness; zero-thickness ones: test_zero_thickness_leaks.py


def slabs() -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, size) of the six wall slabs of ROOM, each WALL thick, outside the room."""
    c, s = np.asarray(ROOM["center"], float), np.asarray(ROOM["size"], float)
    return wall_slabs(c - s / 2, c + s / 2, WALL)


BALL = {
    "type": "sphere",
    "center": [1.0, 0.6, -0.5],
    "radius": 0.5,
    "material": {"color": [0, 0, 0], "emissive": list(EMISSIVE)},
}


def expected_values() -> np.ndarray:
    wall = srgb8(AMBIENT * ALBEDO)
    return np.array([[wall] * 3, srgb8(np.asarray(EMISSIVE))])


def leaks(level: np.ndarray) -> int:
    """Texels that are neither the walls' nor the ball's value (within one step)."""
    rgb = level[..., :3].astype(np.int64).reshape(-1, 1, 3)
    near = np.abs(rgb - expected_values()[None]).max(axis=-1) <= 1
    return int((~near.any(axis=1)).sum())


def room_request(shadows: bool, samples: int, n: int = 64) -> dict:
    return {
        "size": n,
        "samples": samples,
        "layout": "faces",
        "position": [-1.2, 1.4, 1.1],
        "scene": {
            "background": {"type": "color", "color": [20.0, 20.0, 20.0]},
            "ambient": [AMBIENT] * 3,
            "bounces": 0,  # the walls' inter-reflection: tests/lighting/test_sky_light.py
            "lights": [
                {
                    "type": "directional",
                    "direction": s.tolist(),
                    "intensity": 50.0,
                    "shadows": shadows,
                }
                for s in SUNS
            ],
            "objects": [
                *(
                    {
                        "type": "box",
                        "center": c.tolist(),
                        "size": z.tolist(),
                        "material": {"color": [ALBEDO] * 3},
                    }
                    for c, z in slabs()
                ),
                BALL,
            ],
        },
    }


def test_sun_outside_a_closed_room_does_not_leak() -> None:
    assert leaks(faces(room_request(True, 1))) == 0
    assert leaks(faces(room_request(False, 1))) > 1000


@pytest.mark.parametrize("samples", [1, 4])
def test_room_with_suns_reads_as_the_room_without_lights(samples: int) -> None:
    """Anti-aliased texels mix the ball and the walls: compare with no lights at all."""
    dark = room_request(True, samples)
    dark["scene"]["lights"] = []
    reference = rgb(dark)
    sunny = rgb(room_request(True, samples))
    assert np.abs(sunny - reference).max() <= 1


def room_glb(travel: np.ndarray) -> bytes:
    """The room's six slabs as box meshes, with a sun shining along `travel`."""
    b = GltfBuilder()
    mat = b.add_material(base_color=(ALBEDO, ALBEDO, ALBEDO, 1.0), metallic=0.0)
    unit = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b_, c, d in quads for t in ((a, b_, c), (a, c, d))]
    for centre, size in slabs():
        pos = (unit * size + centre)[np.array(tris).ravel()]
        fn = np.cross(pos[1::3] - pos[0::3], pos[2::3] - pos[0::3])
        normals = np.repeat(fn / np.linalg.norm(fn, axis=1, keepdims=True), 3, axis=0)
        mesh = b.add_mesh([b.primitive(pos, normals=normals, material=mat)])
        b.add_node(mesh=mesh, root=True)
    z = -travel / np.linalg.norm(travel)  # a light shines along its node's -Z
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(z, x), z
    sun = b.add_node(matrix=m, root=True)
    b.add_light("directional", node=sun, intensity=50.0)
    return b.glb()


@pytest.mark.parametrize("file_shadows", [True, False])
def test_glTF_room_with_its_own_sun(file_shadows: bool) -> None:
    """The file's sun, shadowed by default, changes nothing inside: the probe reads as the
    same file with `gltf.lights` off (cracks of the tessellation, if any, are in both)."""
    scenes = MemoryScenes()
    scene_id = scenes.add(room_glb(SUNS[0]))
    req = room_request(True, 1)
    req["scene"]["lights"] = []
    req["scene"]["objects"] = [BALL]
    req["scene"]["gltf"] = {"id": scene_id, "lights": False}
    reference = rgb(req, scenes)
    req["scene"]["gltf"] = {"id": scene_id, "shadows": file_shadows}
    diff = np.abs(rgb(req, scenes) - reference).max(axis=-1)
    if file_shadows:
        assert diff.max() <= 1
    else:
        assert (diff > 1).sum() > 1000
