"""Issue 10, shadows and seams: with every kind of light casting shadows over objects that
straddle every cube edge, adjacent faces still share identical edge texels at every mip
level and sample count, and the shadows do change the image (the check is not vacuous)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.readers import levels_from_output
from tests.scenes import edge_scene
from tests.test_seams import edge_steps


def shadowed_scene(shadows: bool) -> dict[str, Any]:
    scene = edge_scene(11)
    scene["lights"] = [
        {"type": "directional", "direction": [-0.3, -1, -0.5], "intensity": 3.0},
        {"type": "point", "position": [0.5, 1.0, 0.4], "intensity": 15.0, "range": 12.0},
        {
            "type": "spot",
            "position": [-0.5, 2.0, 0.3],
            "direction": [0.2, -1.0, 0.1],
            "intensity": 30.0,
            "outer_cone_angle": 1.0,
        },
    ]
    for light in scene["lights"]:
        light["shadows"] = shadows
    scene["shadow_map_size"] = 512
    return scene


def levels(samples: int, pixel: str, shadows: bool) -> list[np.ndarray]:
    req = validate_request(
        {
            "size": 64,
            "format": "ktx2",
            "pixel": pixel,
            "mipmaps": True,
            "samples": samples,
            "scene": shadowed_scene(shadows),
        }
    )
    return levels_from_output("ktx2", "", render_request(req).data)


@pytest.mark.parametrize("samples", [1, 4])
@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
def test_shadowed_edges_are_shared_at_every_level(samples: int, pixel: str) -> None:
    shadowed = levels(samples, pixel, True)
    assert len(shadowed) == 7
    for level in shadowed:
        if level.shape[1] == 1:
            assert (level == level[0]).all()
            continue
        assert edge_steps(level) == 0.0, level.shape
    unshadowed = levels(samples, pixel, False)[0].astype(np.float64)
    changed = np.abs(shadowed[0].astype(np.float64) - unshadowed).max(axis=-1) > 0
    assert changed.mean() > 0.05
