"""`make bench`'s glTF section keeps working: the grid scene is a valid file with one
helmet per grid cell, and the pyrender comparison script runs (small sizes, no timing)."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench import gltf_bench
from renderer.gltf import import_gltf
from tests.gltf.render_probe import MemoryScenes, render, request
from tests.gltf.samples import SET_UP
from tests.setup_steps import need_dir, need_module


@pytest.fixture(autouse=True)
def _helmet() -> None:
    need_dir(gltf_bench.HELMET, SET_UP)


@pytest.mark.slow
def test_grid_scene_instances_the_helmet_per_cell() -> None:
    one, four = import_gltf(gltf_bench.grid_glb(1)), import_gltf(gltf_bench.grid_glb(2))
    assert len(four.items) == 4 * len(one.items)
    assert four.triangle_count == 4 * one.triangle_count
    scenes = MemoryScenes()
    result = render(request(scenes.add(gltf_bench.grid_glb(2)), 16), scenes)
    assert result.scene_cache == "miss" and result.upload_ms > 0


@pytest.mark.slow
def test_pyrender_script_renders_six_faces(tmp_path: Path) -> None:
    need_module("pyrender")  # the test extra brings the bench extra
    need_module("trimesh")
    path = tmp_path / "grid.glb"
    path.write_bytes(gltf_bench.grid_glb(1))
    out = gltf_bench._pyrender(path, repeat=1, n=16)
    assert out is not None and out["render_ms"] > 0 and out["script_ms"] >= out["load_ms"]
