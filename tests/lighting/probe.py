"""Render a request's six faces for the lighting tests (the one place they call the
renderer; the references are in geometry.py)."""

from __future__ import annotations

import numpy as np

from renderer.pipeline import SceneSource, render_request
from renderer.validate import validate_request
from tests.readers import levels_from_output


def faces(req: dict, scenes: SceneSource | None = None) -> np.ndarray:
    """(6, n, n, 4) uint8 faces of a PNG `faces` render, read back with our PNG reader."""
    result = render_request(validate_request(req), scenes)
    (level,) = levels_from_output("png", "faces", result.data)
    return level


def rgb(req: dict, scenes: SceneSource | None = None) -> np.ndarray:
    """The faces' RGB as int64, for differences."""
    return faces(req, scenes)[..., :3].astype(np.int64)
