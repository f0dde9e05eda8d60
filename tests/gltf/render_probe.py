"""Render glTF bytes the way the service does (pipeline.render_request with a SceneSource),
and read the faces back with the project's independent readers."""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

from renderer.pipeline import RenderResult, render_request
from renderer.validate import validate_request
from tests.readers import levels_from_output

BLACK = {"background": {"type": "color", "color": [0, 0, 0]}, "ambient": [0, 0, 0]}


class MemoryScenes:
    """A SceneSource over files held in memory, keyed by their SHA-256 like the store."""

    def __init__(self) -> None:
        self.files: dict[str, bytes] = {}
        self.reads = 0

    def add(self, data: bytes) -> str:
        scene_id = hashlib.sha256(data).hexdigest()
        self.files[scene_id] = data
        return scene_id

    def read(self, scene_id: str) -> bytes:
        self.reads += 1
        return self.files[scene_id]


def request(scene_id: str | None, size: int, seam: str = "fov", **fields: Any) -> dict[str, Any]:
    scene = {**BLACK, **fields.pop("scene", {})}
    if scene_id is not None:
        scene.setdefault("gltf", scene_id)
    # PNG faces are read in-process; mip levels need KTX2 (read with ktx-parse under Node).
    out = {"format": "ktx2"} if fields.get("mipmaps") else {"layout": "faces"}
    return {"size": size, "seam": seam, **out, "scene": scene, **fields}


def render(body: dict[str, Any], scenes: MemoryScenes | None = None) -> RenderResult:
    return render_request(validate_request(body), scenes)


def render_levels(
    data: bytes, size: int, seam: str = "fov", **fields: Any
) -> tuple[list[np.ndarray], RenderResult]:
    """Every level (6, n, n, 4) uint8 of the glTF file rendered on black with no lights."""
    scenes = MemoryScenes()
    body = request(scenes.add(data), size, seam, **fields)
    result = render(body, scenes)
    return levels_from_output(body.get("format", "png"), "faces", result.data), result
