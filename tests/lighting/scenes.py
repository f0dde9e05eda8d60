"""Request scenes several lighting tests share."""

from __future__ import annotations

from typing import Any

import numpy as np

SPHERE_CENTRE, SPHERE_RADIUS = np.array([0.0, 1.0, 0.0]), 1.0  # touching the ground at 0


def sphere_on_ground(
    travel: list[float], shadows: bool, half: float, ambient: float, albedo: float
) -> dict[str, Any]:
    """A unit sphere resting on a square ground plane 2·half wide, under one sun of
    intensity 2 shining along `travel`, on a black background, direct light only."""
    return {
        "background": {"type": "color", "color": [0, 0, 0]},
        "ambient": [ambient] * 3,
        "bounces": 0,  # direct light only: no light reflected off the other surfaces
        "lights": [
            {"type": "directional", "direction": travel, "intensity": 2.0, "shadows": shadows}
        ],
        "objects": [
            {
                "type": "sphere",
                "center": SPHERE_CENTRE.tolist(),
                "radius": SPHERE_RADIUS,
                "segments": [128, 64],
            },
            {
                "type": "plane",
                "size": [2 * half, 2 * half],
                "material": {"color": [albedo] * 3, "roughness": 1.0},
            },
        ],
    }
