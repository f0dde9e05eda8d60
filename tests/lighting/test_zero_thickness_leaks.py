"""Issue 19, leaks: interiors whose walls have no thickness (request planes, a box seen from
inside, glTF single-sided quads) and with thick walls, under suns, point and spot lights,
at shadow map sizes from 47 texels to the largest the API accepts (leak_scenes.MAP_SIZES),
from one of each scene's eyes per size (smaller maps, and a joint seen edge-on from far,
still leak: docs/lighting.md, "Shadow bias"). Texels that the numpy reference
(tests/lighting/leak_scenes.py) finds out of every light's reach, with 2 texels of margin,
must read no more than 1/255 above the same probe with no lights (its own ambient, and
with bounces the walls' inter-reflection of it)."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import pytest

from tests.gltf.builder import GltfBuilder
from tests.gltf.render_probe import MemoryScenes
from tests.lighting import leak_scenes as ls

N = 32  # probe faces: small, the joints still cover many texels from these eyes
SCENES = {
    "planes room": ls.room,
    "box room": ls.box_room,
    "thick room": ls.thick_room,
    "thin wall": ls.partition,
    "corridor": ls.corridor,
}


@cache
def scene(name: str) -> ls.Scene:
    return SCENES[name]()


@cache
def dark(name: str, eye: int, bounces: int) -> np.ndarray:
    """The probe with no lights: what the room's own ambient gives."""
    s = scene(name)
    return ls.linear(s.request(None, s.eyes[eye], N, 16, bounces))


@cache
def judged(name: str, light: int, eye: int) -> np.ndarray:
    s = scene(name)
    return ls.reference_dark(s, ls.lights_for(s)[light], s.eyes[eye], N)


def leaks(name: str, size: int, bounces: int = 0, **light: Any) -> list[str]:
    """Every light of the scene, from one of its eyes (which one turns with the size):
    'light: max excess / texels over 1/255' for those that leak."""
    s = scene(name)
    out = []
    for i, src in enumerate(ls.lights_for(s)):
        eye = (size + i) % len(s.eyes)
        req = s.request({**src, **light}, s.eyes[eye], N, size, bounces)
        lit = ls.linear(req)
        top, count = ls.excess(lit, dark(name, eye, bounces), judged(name, i, eye))
        assert judged(name, i, eye).mean() > 0.3  # most of what the probe sees is dark
        if count:
            out.append(f"{src['type']} {src.get('direction', src.get('position'))}: "
                       f"{top:.4f} / {count}")  # fmt: skip
    return out


@pytest.mark.parametrize("size", ls.MAP_SIZES)
def test_closed_room_of_planes_does_not_leak(size: int) -> None:
    assert leaks("planes room", size) == []


@pytest.mark.parametrize("size", [47, 97, 1024, 4096])
@pytest.mark.parametrize("name", ["box room", "thick room"])
def test_box_room_and_thick_walls_do_not_leak(name: str, size: int) -> None:
    assert leaks(name, size) == []


@pytest.mark.parametrize("size", [97, 256, 4096])
@pytest.mark.parametrize("bounces", [0, 1])
def test_a_thin_wall_keeps_the_closed_half_dark(size: int, bounces: int) -> None:
    """A sun over the open half, a point and a spot light in it: the closed half behind a
    zero-thickness wall sees its own walls only, so with the default bounce as well. From
    97 texels: at 47 and 64 a few texels still leak (docs/lighting.md, "Shadow bias")."""
    assert leaks("thin wall", size, bounces) == []


@pytest.mark.parametrize("size", [47, 64, 512, 4096])
def test_the_unlit_leg_of_an_L_corridor_stays_dark(size: int) -> None:
    assert leaks("corridor", size) == []


@pytest.mark.parametrize("size", [47, 256])
def test_a_sun_outside_bounces_nothing_into_the_room(size: int) -> None:
    """With `bounces: 1` the room is lit by the probe of bounce 0 taken inside it: if a
    shadow leaked there, the leak would light every wall. It must equal the lit-less room,
    which the walls' inter-reflection of the ambient does brighten."""
    s = scene("planes room")
    for k, travel in enumerate(ls.SUNS):
        eye = (size + k) % len(s.eyes)
        lit = ls.linear(s.request(ls.sun(travel), s.eyes[eye], N, size, 1))
        top, count = ls.excess(lit, dark("planes room", eye, 1), np.ones(lit.shape[:-1], bool))
        assert count == 0, (travel, top, count)
    assert (dark("planes room", 0, 1) > dark("planes room", 0, 0) + 1e-3).mean() > 0.5


@pytest.mark.parametrize("name", list(SCENES))
def test_without_shadows_the_lights_do_reach_the_judged_texels(name: str) -> None:
    """The checks above have something to catch: unshadowed, every light brightens them."""
    s = scene(name)
    for i, src in enumerate(ls.lights_for(s)):
        req = s.request({**src, "shadows": False}, s.eyes[0], N, 64, 0)
        top, count = ls.excess(ls.linear(req), dark(name, 0, 0), judged(name, i, 0))
        assert top > 0.05 and count > 50, (src, top, count)


def quad_room_glb() -> bytes:
    """The room as six single-sided quads facing in (glTF's default: back faces culled)."""
    b = GltfBuilder()
    mat = b.add_material(base_color=(ls.ALBEDO, ls.ALBEDO, ls.ALBEDO, 1.0), metallic=0.0)
    for r in ls.box_rects(ls.ROOM_LO, ls.ROOM_HI):
        c = r.corners().astype(np.float32)
        n = np.zeros((4, 3), np.float32)
        n[:, r.axis] = r.inward
        idx = np.array([0, 1, 2, 0, 2, 3], np.uint32)
        b.add_node(mesh=b.add_mesh([b.primitive(c, idx, normals=n, material=mat)]), root=True)
    return b.glb()


@pytest.mark.parametrize("size", [47, 1024])
def test_glTF_room_of_single_sided_quads_does_not_leak(size: int) -> None:
    s = scene("planes room")
    memory = MemoryScenes()
    gltf = {"id": memory.add(quad_room_glb()), "lights": False}
    for i, src in enumerate(ls.lights_for(s)):
        eye = (size + i) % len(s.eyes)
        base = s.request(None, s.eyes[eye], N, size, 0)
        base["scene"]["objects"] = []
        base["scene"]["gltf"] = gltf
        reference = ls.linear(base, memory)
        lit_req = {**base, "scene": {**base["scene"], "lights": [src]}}
        top, count = ls.excess(ls.linear(lit_req, memory), reference, judged("planes room", i, eye))
        assert count == 0, (src, top, count)


@pytest.mark.parametrize("size", [64, 1024])
def test_a_low_sun_on_a_ground_seen_at_a_grazing_angle_shows_no_acne(size: int) -> None:
    """The ground is its own caster here (a ball under it keeps it off the scene box's
    faces): lit 80 degrees from its normal and seen from 0.3 m above, moving the lookup
    towards the probe clears nothing, the offset across the light has to."""
    travel = [np.sin(np.radians(80.0)), -np.cos(np.radians(80.0)), 0.0]
    req = {
        "size": N,
        "position": [0.0, 0.3, 0.0],
        "format": "ktx2",
        "pixel": "rgba16f",
        "scene": {
            "background": {"type": "color", "color": [0.0, 0.0, 0.0]},
            "ambient": [0.0, 0.0, 0.0],
            "bounces": 0,
            "shadow_map_size": size,
            "lights": [{"type": "directional", "direction": travel, "intensity": 10.0}],
            "objects": [
                {"type": "plane", "size": [40.0, 40.0], "material": {"roughness": 1.0}},
                {"type": "sphere", "center": [0.0, -3.0, 0.0], "radius": 0.5},
            ],
        },
    }
    shadowed = ls.linear(req)
    req["scene"]["lights"][0]["shadows"] = False
    lit = ls.linear(req)
    ground = lit.max(axis=-1) > 0.05
    assert ground.sum() > 2000
    assert np.abs(shadowed - lit)[ground].max() <= ls.STEP
