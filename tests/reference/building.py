"""Building blocks of the reference scenes: a Scene (its request, a name per object), walls
as 0.12 m boxes behind a room's inside faces or as zero-thickness planes on them."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

WALL = 0.12
DIFFUSE = {"color": [0.75, 0.75, 0.75], "roughness": 1.0, "metallic": 0.0}


@dataclass
class Scene:
    name: str
    position: list[float]
    lights: list[dict]
    objects: list[dict] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    background: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def add(self, name: str, obj: dict) -> None:
        self.names.append(name)
        self.objects.append(obj)

    def traceable(self) -> Scene:
        """This scene for the path tracer: its spot lights left out (Mitsuba's `spot` falls
        off linearly in angle, KHR_lights_punctual's as t^2 in cosine: not the same light)."""
        lights = [light for light in self.lights if light["type"] != "spot"]
        return Scene(self.name, self.position, lights, self.objects, self.names, self.background)

    def request(self, n: int, *, bounces: int = 0, sky_light: float = 0.0) -> dict:
        return {
            "size": n,
            "seam": "none",
            "format": "ktx2",
            "pixel": "rgba16f",
            "position": self.position,
            "scene": {
                "background": {"type": "color", "color": self.background},
                "ambient": [0.0, 0.0, 0.0],
                "bounces": bounces,
                "sky_light": sky_light,
                "lights": self.lights,
                "objects": self.objects,
            },
        }


def slab(
    sc: Scene,
    name: str,
    lo: list[float],
    hi: list[float],
    axis: int,
    inward: int,
    thin: bool,
    mat: dict,
) -> None:
    """A wall on the interior face of the box [lo, hi] (a plane there, facing `inward` along
    `axis`), or a box WALL thick behind it, overlapping its neighbours at the corners."""
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    face = lo_a[axis] if inward > 0 else hi_a[axis]
    if thin:
        centre = (lo_a + hi_a) / 2
        centre[axis] = face
        normal = [0.0, 0.0, 0.0]
        normal[axis] = float(inward)
        size_uv = _plane_size(hi_a - lo_a, axis)
        sc.add(
            name,
            {
                "type": "plane",
                "center": centre.tolist(),
                "normal": normal,
                "size": size_uv,
                "material": mat,
            },
        )
        return
    lo_b, hi_b = lo_a - WALL, hi_a + WALL
    lo_b[axis], hi_b[axis] = (face - WALL, face) if inward > 0 else (face, face + WALL)
    sc.add(
        name,
        {
            "type": "box",
            "center": ((lo_b + hi_b) / 2).tolist(),
            "size": (hi_b - lo_b).tolist(),
            "material": mat,
        },
    )


def _plane_size(ext: np.ndarray, axis: int) -> list[float]:
    """[width, height] of a plane with its normal along `axis` (README: u = Y x n, v = n x u):
    for a wall (normal X or Z) u is horizontal and v is Y; for a floor u = X, v = Z."""
    if axis == 1:
        return [float(ext[0]), float(ext[2])]
    return [float(ext[2 if axis == 0 else 0]), float(ext[1])]


def room(
    sc: Scene,
    lo: list[float],
    hi: list[float],
    thin: bool,
    mats: dict[str, dict],
    skip: tuple[str, ...] = (),
) -> None:
    """Six walls of the box [lo, hi], named floor, ceiling, -x, +x, -z, +z."""
    for name, axis, inward in (
        ("floor", 1, 1),
        ("ceiling", 1, -1),
        ("-x", 0, 1),
        ("+x", 0, -1),
        ("-z", 2, 1),
        ("+z", 2, -1),
    ):
        if name not in skip:
            slab(sc, name, lo, hi, axis, inward, thin, mats.get(name, DIFFUSE))


def sphere(center: list[float], radius: float, mat: dict) -> dict:
    return {
        "type": "sphere",
        "center": center,
        "radius": radius,
        "segments": [128, 64],
        "material": mat,
    }


def box(center: list[float], size: list[float], mat: dict, yaw: float = 0.0) -> dict:
    rot = [0.0, float(np.sin(yaw / 2)), 0.0, float(np.cos(yaw / 2))]
    return {"type": "box", "center": center, "size": size, "rotation": rot, "material": mat}
