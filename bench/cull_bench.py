"""Per-face culling of large meshes (renderer/render/chunks.py): the six-face cost per
triangle of a probe at N = 256, with uploads cut into chunks of the default size against
uploads culled by whole items only (the culling before chunks) and against no culling at
all (`chunk_triangles=0`: every face draws every triangle), in turns.

Scenes: a bumpy sphere of 1.2M triangles written row by row around the probe (one item,
so only chunks can cull it), and DamagedHelmet on the 8 x 8 grid of gltf_bench.py (64
items of 15,452 triangles, the probe in the middle). Requests: plain (ambient only, no sky
light) and lit (a shadowed directional and point light, the maps drawn for every probe: the shadow
tiles cull too).
Per triangle: (render - the same request with an empty scene) / triangles; `faces/tri` is
how many of the six faces draw a triangle on average.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bench.costly_scenes_bench import _glb
from bench.gltf_bench import grid_glb
from renderer.conventions import FACE_BASIS
from renderer.gltf import import_gltf
from renderer.gltf.model import ImportedScene
from renderer.render.chunks import DEFAULT_CHUNK_TRIANGLES
from renderer.render.face_render import CubeRenderer, get_renderer
from renderer.render.gltf_draw import frustum_planes
from renderer.render.gltf_scene import GpuScene
from renderer.validate import validate_request

N = 256
EYE = [0.0, 0.3, 0.0]


def sphere_glb(rows: int = 600, cols: int = 1000) -> bytes:
    """2 * rows * cols triangles of a bumpy sphere of radius ~3 about the origin."""
    th = np.linspace(0.0, math.pi, rows + 1)
    ph = np.linspace(0.0, 2.0 * math.pi, cols + 1)
    t, p = np.meshgrid(th, ph, indexing="ij")
    r = 3.0 + 0.2 * np.sin(7 * t) * np.cos(5 * p)
    pos = np.stack([r * np.sin(t) * np.cos(p), r * np.cos(t), r * np.sin(t) * np.sin(p)], -1)
    pos = pos.reshape(-1, 3).astype(np.float32)
    v = np.arange((rows + 1) * (cols + 1), dtype=np.uint32).reshape(rows + 1, cols + 1)
    idx = np.stack([v[:-1, :-1], v[1:, :-1], v[:-1, 1:], v[:-1, 1:], v[1:, :-1], v[1:, 1:]], -1)
    idx = idx.reshape(-1)
    nrm = (-pos / np.linalg.norm(pos, axis=1, keepdims=True)).astype(np.float32)  # inward
    body = pos.tobytes() + nrm.tobytes() + idx.tobytes()
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3",
             "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
            {"bufferView": 1, "componentType": 5126, "count": len(pos), "type": "VEC3"},
            {"bufferView": 2, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos.nbytes},
            {"buffer": 0, "byteOffset": pos.nbytes, "byteLength": nrm.nbytes},
            {"buffer": 0, "byteOffset": 2 * pos.nbytes, "byteLength": idx.nbytes},
        ],
    }  # fmt: skip
    return _glb(doc, body)


def _request(gltf: bool, lit: bool) -> Any:
    scene: dict[str, Any] = {
        "background": {"type": "color", "color": [0.2, 0.3, 0.5]},
        "ambient": [0.5, 0.5, 0.5], "sky_light": 0.0, "bounces": 0,
    }  # fmt: skip
    if gltf:
        scene["gltf"] = "0" * 64
    if lit:
        scene["lights"] = [
            {"type": "directional", "direction": [-0.3, -1, -0.2], "intensity": 2.0},
            {"type": "point", "position": [0.4, 0.8, 0.3], "intensity": 5.0},
        ]
    return validate_request({"size": N, "position": EYE, "layout": "faces", "scene": scene})


def faces_per_triangle(gpu: GpuScene, triangles: int) -> float:
    eye = np.asarray(EYE)
    tan = (N / 2) / (N / 2 - 0.5)  # seam "fov"
    drawn = 0
    for face in range(6):
        fwd, right, down = FACE_BASIS[face]
        planes = frustum_planes(fwd, right, down, tan)
        for r in (*gpu.opaque, *gpu.blend):
            drawn += sum(count for _, count in r.runs(eye, planes))
    return drawn / 3 / triangles


def _const(scene: ImportedScene) -> Callable[[], ImportedScene]:
    return lambda: scene


def _probe(r: CubeRenderer, gpu: GpuScene, req: Any) -> Callable[[], Any]:
    return lambda: _cold(r).render(req, gltf=gpu)


def _cold(r: CubeRenderer) -> CubeRenderer:
    r.shadow_maps.clear()
    return r


def _ms(fn: Callable[[], Any]) -> float:
    t = time.perf_counter()
    fn()
    return (time.perf_counter() - t) * 1e3


def _times(
    renderers: list[CubeRenderer], gpus: list[GpuScene], lit: bool, repeats: int
) -> list[float]:
    """Best ms of the empty scene, then of each renderer, in turns."""
    req, empty = _request(True, lit), _request(False, lit)
    for r, g in zip(renderers, gpus, strict=True):  # warm: programs and targets
        r.render(req, gltf=g)
    renderers[0].render(empty)
    t: list[list[float]] = [[] for _ in range(len(renderers) + 1)]
    for _ in range(repeats):  # shadow maps drawn each time (cold), as for a new scene
        t[0].append(_ms(lambda: _cold(renderers[0]).render(empty)))
        for i, (r, g) in enumerate(zip(renderers, gpus, strict=True)):
            t[i + 1].append(_ms(_probe(r, g, req)))
    return [min(x) for x in t]


KINDS = [("none", 0), ("items", 1 << 30), ("chunks", DEFAULT_CHUNK_TRIANGLES)]


def run(quick: bool = False) -> str:
    repeats = 3 if quick else 5
    ctx = get_renderer().ctx
    renderers = [CubeRenderer(ctx, chunk_triangles=size) for _, size in KINDS]
    lines = [
        f"N = {N}, ms, best of {repeats} in turns. Culled by: none (every face draws every "
        f"triangle), items (whole items), chunks ({DEFAULT_CHUNK_TRIANGLES} triangles, the "
        "default). us/tri = (render - empty scene) / triangles; faces/tri: faces drawing a "
        "triangle, on average (chunks)",
        f"{'scene':38} {'request':7} {'empty':>6} {'none':>7} {'items':>7} {'chunks':>7} "
        f"{'us/tri none':>12} {'items':>6} {'chunks':>6} {'faces/tri':>9}",
    ]
    scenes: list[tuple[str, Callable[[], bytes]]] = [
        ("sphere, 1 item, row by row", sphere_glb),
        ("DamagedHelmet x 64 (64 items)", grid_glb),
    ]
    try:
        for label, make in scenes:
            imported = import_gltf(make())
            tris = sum(it.triangle_count for it in imported.items)
            gpus = [r.scenes.get(label, _const(imported))[0] for r in renderers]
            for lit in (False, True):
                e, *ms = _times(renderers, gpus, lit, repeats)
                per = " ".join(
                    f"{1e3 * (m - e) / tris:{w}.3f}" for m, w in zip(ms, (12, 6, 6), strict=True)
                )
                lines.append(
                    f"{label + f' ({tris:,})':38} {'lit' if lit else 'plain':7} {e:6.1f} "
                    + " ".join(f"{m:7.1f}" for m in ms)
                    + f" {per} {faces_per_triangle(gpus[-1], tris):9.2f}"
                )
    finally:
        for r in renderers:
            r.release()
    return "\n".join(lines)


if __name__ == "__main__":
    print(run())
