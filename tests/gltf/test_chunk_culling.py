"""Per-face chunk culling (renderer/render/chunks.py) changes no byte: the same scenes drawn
by a renderer whose uploads cut items into chunks of CHUNKED triangles, culled per probe face
and per shadow tile, and by one that culls nothing (`chunk_triangles=0`: every face and
tile draws every triangle), give identical levels. A shadowed directional and point light of the
request beside the file's own lights, the probe inside each model so that chunks straddle
the faces."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from renderer.conventions import FACE_BASIS
from renderer.gltf import import_gltf
from renderer.render.face_render import CubeRenderer, get_renderer
from renderer.render.gltf_draw import frustum_planes
from renderer.render.gltf_scene import GpuScene
from renderer.scenefile import load_scene_file
from renderer.validate import validate_request
from tests.gltf.builder import GltfBuilder
from tests.gltf.samples import sample_file

CHUNKED = 16  # triangles per chunk: many chunks even in the small assets
N = 16
# Textured PBR, the three alpha modes, the file's own point lights, node transforms.
ASSETS = ["DamagedHelmet", "AlphaBlendModeTest", "LightsPunctualLamp", "OrientationTest"]
WITH_SKY_LIGHT = "OrientationTest"  # the defaults: sky light and a bounce


@pytest.fixture(scope="module")
def renderers() -> Iterator[tuple[CubeRenderer, CubeRenderer]]:
    ctx = get_renderer().ctx
    whole, chunked = (
        CubeRenderer(ctx, chunk_triangles=0),
        CubeRenderer(ctx, chunk_triangles=CHUNKED),
    )
    yield whole, chunked
    whole.release()
    chunked.release()


def _body(scene_id: str, eye: list[float], size: int, **scene_fields: Any) -> dict[str, Any]:
    lights = [
        {"type": "directional", "direction": [-0.3, -1, -0.2], "intensity": 2.0},
        {"type": "point", "position": [e + 0.05 for e in eye], "intensity": 3.0},
    ]
    scene = {
        "gltf": {"id": scene_id, "lights": True},
        "background": {"type": "gradient", "zenith": [0.2, 0.3, 0.8], "horizon": [0.9, 0.9, 0.9],
                       "ground": [0.3, 0.25, 0.2]},
        "lights": lights, **scene_fields,
    }  # fmt: skip
    return {"size": size, "position": eye, "layout": "faces", "scene": scene}


def _both(
    renderers: tuple[CubeRenderer, CubeRenderer],
    data: bytes,
    where: float = 0.5,
    size: int = N,
    **scene_fields: Any,
) -> tuple[list[np.ndarray], list[np.ndarray], GpuScene, np.ndarray]:
    scene_id = hashlib.sha256(data).hexdigest()
    imported = import_gltf(data)
    lo, hi = np.asarray(imported.bounds_min), np.asarray(imported.bounds_max)
    eye = lo + where * (hi - lo)
    req = validate_request(_body(scene_id, [float(e) for e in eye], size, **scene_fields))
    out, gpus = [], []
    for r in renderers:
        gpu, _ = r.scenes.get((scene_id, None), lambda: imported)
        gpus.append(gpu)
        out.append(r.render(req, gltf=gpu))
    return out[0], out[1], gpus[1], eye


def _drawn(gpu: GpuScene, eye: np.ndarray, size: int) -> int:
    """Indices the six faces draw."""
    tan = size / (size - 1.0)  # seam "fov"
    drawn = 0
    for face in range(6):
        fwd, right, down = FACE_BASIS[face]
        planes = frustum_planes(fwd, right, down, tan)
        drawn += sum(count for r in (*gpu.opaque, *gpu.blend) for _, count in r.runs(eye, planes))
    return drawn


def _same(whole: list[np.ndarray], chunked: list[np.ndarray]) -> None:
    assert len(whole) == len(chunked)
    for a, b in zip(whole, chunked, strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape
        diff = np.argwhere(np.any(a != b, axis=-1))
        assert not len(diff), f"{len(diff)} texels differ, first (face, row, col) {diff[0]}"


@pytest.mark.parametrize("name", ASSETS)
def test_culled_chunks_render_the_same_bytes(
    renderers: tuple[CubeRenderer, CubeRenderer], name: str
) -> None:
    """Sky light off but in one scene (its chain renders the scene again: slow here)."""
    data = load_scene_file(sample_file(name)).data
    sky = {} if name == WITH_SKY_LIGHT else {"sky_light": 0.0, "bounces": 0}
    whole, chunked, gpu, eye = _both(renderers, data, where=0.45, **sky)
    _same(whole, chunked)
    assert any(r.chunks is not None and len(r.chunks.firsts) > 1 for r in gpu.opaque + gpu.blend)


def _sphere(rows: int, cols: int) -> bytes:
    """A bumpy closed sphere of 2 * rows * cols triangles written row by row (as a
    terrain or scan often is), the probe inside it."""
    th = np.linspace(0.0, math.pi, rows + 1)
    ph = np.linspace(0.0, 2.0 * math.pi, cols + 1)
    t, p = np.meshgrid(th, ph, indexing="ij")
    radius = 2.0 + 0.15 * np.sin(7 * t) * np.cos(5 * p)
    pos = np.stack(
        [radius * np.sin(t) * np.cos(p), radius * np.cos(t), radius * np.sin(t) * np.sin(p)], -1
    ).reshape(-1, 3)
    v = np.arange((rows + 1) * (cols + 1)).reshape(rows + 1, cols + 1)
    a, b, c, d = v[:-1, :-1], v[:-1, 1:], v[1:, :-1], v[1:, 1:]
    idx = np.stack([a, c, b, b, c, d], -1).reshape(-1, 3)
    builder = GltfBuilder()
    mat = builder.add_material(base_color=(0.8, 0.6, 0.4, 1.0))
    normals = (-pos / np.linalg.norm(pos, axis=1, keepdims=True)).astype(np.float32)  # inward
    prim = builder.primitive(pos.astype(np.float32), idx, normals=normals, material=mat)
    mesh = builder.add_mesh([prim])
    builder.add_node(mesh=mesh, root=True)
    return builder.glb()


# Unshadowed: a shadow map of a million triangles costs more than this test may.
LAMP = {"type": "point", "position": [0.5, 0.3, 0.2], "intensity": 4.0, "shadows": False}


def test_a_million_triangles_render_the_same_bytes_and_each_is_drawn_about_once(
    renderers: tuple[CubeRenderer, CubeRenderer],
) -> None:
    rows, cols = 500, 1000  # 1,000,000 triangles
    whole, chunked, gpu, eye = _both(
        renderers, _sphere(rows, cols), size=8, sky_light=0.0, bounces=0, lights=[LAMP]
    )
    _same(whole, chunked)
    assert len(np.unique(whole[0].reshape(-1, 4), axis=0)) > 8  # the sphere is seen, and lit
    # The six faces draw each triangle about once (a chunk on an edge: twice), not 6 times.
    faces_per_triangle = _drawn(gpu, eye, 8) / (3 * 2 * rows * cols)
    assert faces_per_triangle < 1.3
