"""Issue 20, shared shadow maps: a map does not depend on the probe position, so a second
probe of the scene (and every bounce probe) reuses the one drawn first, with the bytes of
drawing its own; a different light, scene or map size draws a new one."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from renderer.pipeline import render_request
from renderer.render.face_render import get_renderer
from renderer.validate import validate_request
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.gltf.render_probe import MemoryScenes

SUN = {"type": "directional", "direction": [0.4, -1.0, -0.3], "intensity": 3.0}
LAMP = {"type": "point", "position": [1.5, 2.5, -1.0], "intensity": 15.0}
SPOT = {
    "type": "spot",
    "position": [-1.5, 3.0, -1.0],
    "direction": [0.3, -1.0, 0.0],
    "intensity": 20.0,
    "outer_cone_angle": 0.7,
}


def scene(**over: Any) -> dict[str, Any]:
    objects = [
        {"type": "plane", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [10, 10]},
        {"type": "sphere", "center": [0, 0.6, -1.5], "radius": 0.6},
        {"type": "box", "center": [1.2, 0.4, -0.5], "size": [0.5, 0.8, 0.5]},
        {"type": "box", "center": [-1.0, 0.5, -2.0], "size": [0.6, 1.0, 0.6]},
    ]
    return {"objects": objects, "lights": [SUN, LAMP], "shadow_map_size": 128, **over}


def render(position: list[float], sc: dict[str, Any], scenes: Any = None) -> bytes:
    body = {"size": 16, "position": position, "format": "ktx2", "pixel": "rgba16f"}
    req = validate_request({**body, "mipmaps": False, "scene": sc})
    return render_request(req, scenes).data


def fresh(position: list[float], sc: dict[str, Any], scenes: Any = None) -> bytes:
    """Rendered with nothing kept: its own maps, its own chain."""
    r = get_renderer()
    r.shadow_maps.clear()
    r.environments.clear()
    return render(position, sc, scenes)


@pytest.fixture
def maps() -> Iterator[Any]:
    r = get_renderer()
    r.shadow_maps.clear()
    r.environments.clear()
    r.shadow_maps.history.clear()
    yield r.shadow_maps.history


A, B = [0.0, 1.0, 1.0], [-1.5, 0.3, -3.5]


def test_a_second_probe_reuses_the_maps_with_the_same_bytes(maps: Any) -> None:
    sc = scene()  # bounces 1: the bounce probes' maps (at most 256) are kept too
    render(A, sc)
    drawn = [key for key, h in maps if h == "miss"]
    assert len(drawn) == 1  # the bounce probe's map is the probe's at 128 (min(128, 256))
    maps.clear()
    shared = render(B, sc)
    assert [h for _, h in maps] == ["hit", "hit"]  # the bounce probe's, then the probe's
    assert shared == fresh(B, sc)


def test_bounce_probes_share_a_map_of_their_own_size(maps: Any) -> None:
    sc = scene(shadow_map_size=512, bounces=2)
    render(A, sc)
    looked = list(maps)
    # bounce 2's probe (draws the 256 map), bounce 1's (hit), then the probe's 512
    assert [h for _, h in looked] == ["miss", "hit", "miss"]
    maps.clear()
    shared = render(B, sc)
    assert [h for _, h in maps] == ["hit", "hit", "hit"]
    assert shared == fresh(B, sc)


@pytest.mark.parametrize(
    "change",
    [
        {"lights": [SUN, {**LAMP, "position": [-1.0, 2.0, 0.5]}]},
        {"lights": [{**SUN, "direction": [-0.5, -1.0, 0.2]}, LAMP]},
        {"lights": [SUN, SPOT]},
        {"lights": [SUN, {**LAMP, "shadows": False}]},
        {"shadow_map_size": 64},
        {"moved": True},
    ],
    ids=["point-moved", "sun-turned", "spot", "shadows-off", "map-size", "object-moved"],
)
def test_another_light_or_scene_draws_its_own_map(change: dict[str, Any], maps: Any) -> None:
    render(A, scene())
    sc = scene(**{k: v for k, v in change.items() if k != "moved"})
    if "moved" in change:
        sc["objects"][1]["center"] = [0.4, 0.6, -1.2]
    maps.clear()
    other = render(B, sc)
    # The bounce probe's map is new; the probe's is that one (same size: min(128, 256)).
    assert [h for _, h in maps] == ["miss", "hit"]
    assert other == fresh(B, sc)


def test_glTF_scene_maps_are_shared(maps: Any) -> None:
    b = GltfBuilder()
    grey = b.add_material(base_color=(0.7, 0.7, 0.7, 1), metallic=0.0, roughness=0.8)
    pos, uv, idx = quad_arrays(8.0, 8.0)
    floor = b.primitive(pos, idx, uv0=uv, material=grey)
    small = b.primitive(pos * 0.1, idx, uv0=uv, material=grey)
    root = b.add_node(mesh=b.add_mesh([floor]), rotation=(-0.7071, 0, 0, 0.7071), root=True)
    b.add_node(mesh=b.add_mesh([small]), translation=(0, 0.8, -1), rotation=(-0.7071, 0, 0, 0.7071),
               root=True)  # fmt: skip
    lamp = b.add_node(translation=(0.5, 2.5, -1.0), root=True)
    b.add_light("point", intensity=20.0, node=lamp)
    assert root is not None
    scenes = MemoryScenes()
    sc = {"gltf": scenes.add(b.glb()), "lights": [SUN], "shadow_map_size": 128}
    render(A, sc, scenes)
    maps.clear()
    shared = render(B, sc, scenes)
    assert [h for _, h in maps] == ["hit", "hit"]
    assert shared == fresh(B, sc, scenes)
    # The file's lights without shadows: another map.
    off = {**sc, "gltf": {"id": sc["gltf"], "shadows": False}}
    maps.clear()
    assert render(B, off, scenes) == fresh(B, off, scenes)
    assert [h for _, h in maps][0] == "miss"


def test_evicted_maps_go_back_to_the_pool_of_targets(maps: Any) -> None:
    r = get_renderer()
    bound = r.shadow_maps.items.max_bytes
    r.shadow_maps.items.max_bytes = 1  # every atlas is evicted once its render ends
    try:
        one = render(A, scene())
        assert not r.shadow_maps.items.items
        assert len(r.shadow_targets.items) <= r.shadow_targets.capacity
        assert render(A, scene()) == one  # drawn again, into a pooled target
    finally:
        r.shadow_maps.items.max_bytes = bound
