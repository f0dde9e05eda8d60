"""Analytic test scenes."""

from __future__ import annotations

from typing import Any

import numpy as np

# Marker colours, one per face in face order (+X, -X, +Y, -Y, +Z, -Z).
MARKER_COLOURS = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1)]
AXES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]


def markers_scene(origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> dict[str, Any]:
    """Six emissive unlit spheres 6 m from `origin` along each axis, on a black sky."""
    objects = [
        {
            "type": "sphere",
            "center": list(np.add(origin, np.multiply(axis, 6.0))),
            "radius": 2.5,
            "material": {"color": [0, 0, 0], "emissive": list(map(float, colour))},
        }
        for axis, colour in zip(AXES, MARKER_COLOURS, strict=True)
    ]
    return {
        "background": {"type": "color", "color": [0, 0, 0]},
        "ambient": [0, 0, 0],
        "bounces": 0,  # pure colours: no marker reflected in another's glossy black
        "lights": [],
        "objects": objects,
    }


def edge_scene(seed: int = 7) -> dict[str, Any]:
    """Lit, coloured spheres and boxes straddling every cube edge and corner direction."""
    rng = np.random.default_rng(seed)
    dirs = []
    for a in (-1, 1):
        for b in (-1, 1):
            dirs += [(a, b, 0), (a, 0, b), (0, a, b)]
            dirs += [(a, b, c) for c in (-1, 1)]
    objects: list[dict[str, Any]] = []
    for d in dirs:
        d = np.asarray(d, float) / np.linalg.norm(d)
        for dist in (3.0, 7.0):
            jitter = rng.normal(scale=0.15, size=3)
            centre = (d + jitter) * dist
            colour = rng.uniform(0.1, 1.0, size=3)
            if rng.random() < 0.5:
                objects.append(
                    {
                        "type": "sphere",
                        "center": centre.tolist(),
                        "radius": float(0.25 * dist),
                        "segments": [24, 12],
                        "material": {"color": colour.tolist(), "roughness": 0.3},
                    }
                )
            else:
                q = rng.normal(size=4)
                objects.append(
                    {
                        "type": "box",
                        "center": centre.tolist(),
                        "size": [0.4 * dist] * 3,
                        "rotation": (q / np.linalg.norm(q)).tolist(),
                        "material": {"color": colour.tolist(), "roughness": 0.6, "metallic": 0.3},
                    }
                )
    objects.append(
        {
            "type": "plane",
            "center": [0, -1.5, 0],
            "normal": [0, 1, 0],
            "size": [40, 40],
            "material": {"color": [0.7, 0.7, 0.7]},
        }
    )
    return {
        "background": {
            "type": "gradient",
            "zenith": [0.1, 0.2, 0.7],
            "horizon": [0.9, 0.8, 0.7],
            "ground": [0.2, 0.15, 0.1],
        },
        "ambient": [0.05, 0.05, 0.05],
        "lights": [
            {"type": "directional", "direction": [-0.3, -1, -0.5], "intensity": 3.0},
            {"type": "point", "position": [1, 2, 1], "intensity": 15.0, "range": 12.0},
        ],
        "objects": objects,
    }
