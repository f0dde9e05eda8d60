"""The renderer's LRU of uploaded scenes: a second probe of a scene reads and uploads
nothing, the budget in bytes evicts the oldest scene and releases its GL objects, a
request whose scene is missing says so, and a warm-up keeps to the room the working set
leaves."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from renderer import pipeline
from renderer.pipeline import SceneNotFound
from renderer.render.face_render import get_renderer
from renderer.request import GltfRef
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.gltf.render_probe import MemoryScenes, render, request


def _scene(seed: int, texels: int = 64) -> bytes:
    rng = np.random.default_rng(seed)
    b = GltfBuilder()
    img = rng.integers(0, 256, size=(texels, texels, 4), dtype=np.uint8)
    mat = b.add_material(
        emissive=(1, 1, 1), emissive_texture=b.tex(b.add_texture(b.add_image(img)))
    )
    pos, uv, idx = quad_arrays(2, 2)
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx, uv0=uv, material=mat)]),
               translation=(0.0, 0.0, -1.5), root=True)  # fmt: skip
    return b.glb()


@pytest.fixture
def fresh_cache() -> Iterator[None]:
    cache = get_renderer().scenes
    saved = cache.max_bytes
    cache.clear()
    yield
    cache.clear()
    pipeline.set_scene_cache_bytes(saved)


def test_second_probe_is_a_cache_hit_with_the_same_bytes(fresh_cache: None) -> None:
    scenes = MemoryScenes()
    scene_id = scenes.add(_scene(1))
    first = render(request(scene_id, 32), scenes)
    again = render(request(scene_id, 32, position=[0.1, 0.0, 0.0]), scenes)
    assert (first.scene_cache, again.scene_cache) == ("miss", "hit")
    assert scenes.reads == 1 and again.upload_ms == 0.0 and first.upload_ms > 0.0
    assert pipeline.cached_scenes() == [(scene_id, None)]
    # Cold again: the same bytes as from the cache.
    get_renderer().scenes.clear()
    cold = render(request(scene_id, 32), scenes)
    assert cold.scene_cache == "miss" and cold.data == first.data
    assert render(request(scene_id, 32), scenes).data == first.data


def test_byte_budget_evicts_the_oldest_scene_and_releases_it(fresh_cache: None) -> None:
    scenes = MemoryScenes()
    a, b = scenes.add(_scene(1)), scenes.add(_scene(2))
    render(request(a, 16), scenes)
    cache = get_renderer().scenes
    gpu_a = cache.items[(a, None)]
    one_scene = gpu_a.nbytes
    assert one_scene > 64 * 64 * 4  # the texture counts
    pipeline.set_scene_cache_bytes(int(one_scene * 1.5))
    render(request(b, 16), scenes)
    assert pipeline.cached_scenes() == [(b, None)]
    assert type(gpu_a.vbo.mglo).__name__ == "InvalidObject"  # released
    assert all(type(t.mglo).__name__ == "InvalidObject" for t in gpu_a.textures.values())
    assert render(request(a, 16), scenes).scene_cache == "miss"
    # A budget below one scene still renders it, and keeps nothing afterwards.
    pipeline.set_scene_cache_bytes(1)
    assert pipeline.cached_scenes() == []
    assert render(request(b, 16), scenes).scene_cache == "miss"
    assert pipeline.cached_scenes() == []


def test_missing_scene_is_named(fresh_cache: None) -> None:
    scenes = MemoryScenes()
    with pytest.raises(SceneNotFound) as err:
        render(request("ab" * 32, 8), scenes)
    assert err.value.scene_id == "ab" * 32 and "scene.gltf" in str(err.value)
    with pytest.raises(KeyError):  # SceneNotFound is a KeyError too
        render(request("cd" * 32, 8), None)


def _warm(scene_id: str, scenes: MemoryScenes) -> str:
    return pipeline.warm_scene(GltfRef(id=scene_id), scenes)


def test_a_warm_up_only_takes_the_room_the_working_set_leaves(fresh_cache: None) -> None:
    """Warm-ups (after an upload) never evict a scene a render used lately, never hold more
    than the budget, and a warmed scene is a hit for its first render."""
    scenes = MemoryScenes()
    a, b, c, d = (scenes.add(_scene(i)) for i in (1, 2, 3, 4))
    cache = get_renderer().scenes
    render(request(a, 8), scenes)  # a: the working set
    n = cache.items[(a, None)].nbytes  # every _scene() is the same size
    pipeline.set_scene_cache_bytes(int(n * 2.5))
    assert _warm(b, scenes) == "imported"
    gpu_b = cache.items[(b, None)]
    assert _warm(c, scenes) == "imported"  # b (only warmed) makes room, a stays
    assert pipeline.cached_scenes() == [(a, None), (c, None)]
    assert type(gpu_b.vbo.mglo).__name__ == "InvalidObject"  # released
    reads = scenes.reads
    assert _warm(c, scenes) == "hit" and scenes.reads == reads
    first = render(request(c, 8), scenes)  # the first probe after the warm-up
    assert first.scene_cache == "hit" and scenes.reads == reads
    # a and c are now both the working set: d does not fit beside them, and is let go.
    assert _warm(d, scenes) == "no_room"
    assert pipeline.cached_scenes() == [(a, None), (c, None)]
    assert cache.nbytes <= cache.max_bytes
    pipeline.set_scene_cache_bytes(2 * n)  # no room at all: nothing is even read
    reads = scenes.reads
    assert _warm(d, scenes) == "no_room" and scenes.reads == reads
    # Scenes rendered longer ago than the working set's window may be evicted.
    cache.WORKING_SET_S = 0.0
    try:
        assert _warm(d, scenes) == "imported"
        assert pipeline.cached_scenes() == [(c, None), (d, None)]
    finally:
        del cache.WORKING_SET_S
    cache.clear()
    pipeline.set_scene_cache_bytes(n // 2)
    assert _warm(a, scenes) == "too_big" and pipeline.cached_scenes() == []
    pipeline.set_scene_cache_bytes(0)
    assert _warm(a, scenes) == "off"
    with pytest.raises(SceneNotFound):
        pipeline.set_scene_cache_bytes(n)
        _warm("ef" * 32, scenes)
