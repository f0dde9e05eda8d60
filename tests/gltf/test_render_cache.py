"""The renderer's LRU of uploaded scenes: a second probe of a scene reads and uploads
nothing, the budget in bytes evicts the oldest scene and releases its GL objects, and a
request whose scene is missing says so."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from renderer import pipeline
from renderer.pipeline import SceneNotFound
from renderer.render.face_render import get_renderer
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
