"""Built-in scenes: the demo probe and the benchmark scene."""

from __future__ import annotations

from typing import Any


def _mat(
    color: list[float],
    roughness: float = 0.5,
    metallic: float = 0.0,
    emissive: list[float] | None = None,
) -> dict[str, Any]:
    return {
        "color": color,
        "roughness": roughness,
        "metallic": metallic,
        "emissive": emissive or [0.0, 0.0, 0.0],
    }


def bench_scene() -> dict[str, Any]:
    """20 x 20 m ground, a 3x3x3 grid of spheres (r 0.4, 32x16), 8 boxes, 2 lights."""
    objects: list[dict[str, Any]] = [
        {
            "type": "plane",
            "center": [0, 0, 0],
            "normal": [0, 1, 0],
            "size": [20, 20],
            "material": _mat([0.6, 0.6, 0.6], 0.8),
        }
    ]
    for i in range(3):
        for j in range(3):
            for k in range(3):
                color = [0.2 + 0.3 * i, 0.2 + 0.3 * j, 0.2 + 0.3 * k]
                objects.append(
                    {
                        "type": "sphere",
                        "center": [2.0 * (i - 1), 0.6 + 1.2 * j, 2.0 * (k - 1) - 4.0],
                        "radius": 0.4,
                        "segments": [32, 16],
                        "material": _mat(color, 0.2 + 0.3 * k, 0.5 * (i == 2)),
                    }
                )
    for b in range(8):
        x = -7.0 + 2.0 * b
        objects.append(
            {
                "type": "box",
                "center": [x, 0.5, 4.0],
                "size": [1.0, 1.0 + 0.2 * b, 1.0],
                "rotation": [0.0, 0.3826834, 0.0, 0.9238795],
                "material": _mat([0.9, 0.5 + 0.05 * b, 0.2], 0.4),
            }
        )
    return {
        "background": {
            "type": "gradient",
            "zenith": [0.15, 0.3, 0.8],
            "horizon": [0.8, 0.85, 0.9],
            "ground": [0.25, 0.22, 0.2],
        },
        "ambient": [0.05, 0.05, 0.06],
        "lights": [
            {
                "type": "directional",
                "direction": [-0.4, -1.0, -0.3],
                "color": [1.0, 0.95, 0.9],
                "intensity": 3.0,
            },
            {
                "type": "point",
                "position": [0.0, 3.0, 1.0],
                "color": [1.0, 0.8, 0.6],
                "intensity": 20.0,
                "range": 10.0,
            },
        ],
        "objects": objects,
    }


def demo_request() -> dict[str, Any]:
    """The demo probe: the benchmark scene seen from 1.5 m above the ground."""
    return {"size": 256, "position": [0.0, 1.5, 0.0], "scene": bench_scene()}
