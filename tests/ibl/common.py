"""Helpers shared by the IBL tests: render through the pipeline, read back with ktx-parse."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from renderer.conventions import face_directions
from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.readers import ktx_parse, levels_from_ktx2

BLACK: dict[str, Any] = {"background": {"type": "color", "color": [0, 0, 0]}, "ambient": [0, 0, 0]}
DIRECTION_SKY: dict[str, Any] = {"background": {"type": "direction"}, "ambient": [0, 0, 0]}


def render(**fields: Any) -> bytes:
    return render_request(validate_request(fields)).data


def ktx2_levels(data: bytes) -> tuple[list[np.ndarray], dict[str, Any]]:
    """Float levels as ktx-parse reads them, and the cubeprobe.filter record."""
    info = ktx_parse(data)
    kv = {entry["key"]: entry["value"] for entry in info["keyValue"]}
    levels = [lev.astype(np.float64) for lev in levels_from_ktx2(data)]
    return levels, json.loads(kv["cubeprobe.filter"])


def level_directions(n: int, seam: str) -> np.ndarray:
    """Unit direction of every texel; a 1x1 face looks at its centre."""
    return face_directions(n, seam if n > 1 else "none")


def _area(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))


def texel_weights(n: int, seam: str) -> np.ndarray:
    """(n, n) solid angle of each texel's cell. seam "fov": cells end half-way to the next
    centre and at the face edge, so twin edge texels on two faces share one cell."""
    if n == 1:
        return np.full((1, 1), 4 * math.pi / 6)
    if seam == "fov":
        centres = np.linspace(-1.0, 1.0, n)
        edges = np.concatenate([[-1.0], (centres[:-1] + centres[1:]) / 2, [1.0]])
    else:
        edges = np.linspace(-1.0, 1.0, n + 1)
    x0, x1 = edges[:-1][None, :], edges[1:][None, :]
    y0, y1 = edges[:-1][:, None], edges[1:][:, None]
    return _area(x1, y1) - _area(x0, y1) - _area(x1, y0) + _area(x0, y0)
