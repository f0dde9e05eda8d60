"""The reference scenes (issue 19) as cubeprobe requests, each with a name per object.

Walls are boxes 0.12 m thick outside the interior (`thin=False`) or zero-thickness planes on
the interior's faces, facing in (`thin=True`, how most glTF interiors are modelled).
Ambient is 0 (a flat extra term no path tracer has); spheres get 128 x 64 segments so that
the tessellation stays close to Mitsuba's analytic sphere.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

WALL = 0.12
DIFFUSE = {"color": [0.75, 0.75, 0.75], "roughness": 1.0, "metallic": 0.0}
RED = {"color": [0.7, 0.12, 0.1], "roughness": 1.0, "metallic": 0.0}
GREEN = {"color": [0.12, 0.6, 0.15], "roughness": 1.0, "metallic": 0.0}
GLOSSY = {"color": [0.2, 0.35, 0.7], "roughness": 0.3, "metallic": 0.0}
METAL = {"color": [0.95, 0.7, 0.4], "roughness": 0.35, "metallic": 1.0}
SKY = [0.5, 0.7, 1.0]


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


SUN_OUTSIDE = {"type": "directional", "direction": [0.3, -1.0, 0.45], "intensity": 6.0}


def closed_room(thin: bool = False) -> Scene:
    sc = Scene(
        "closed room",
        [0.2, 1.3, 0.5],
        [
            {"type": "point", "position": [0.6, 2.4, -0.4], "intensity": 12.0},
            SUN_OUTSIDE,  # outside: must light nothing
        ],
    )
    room(sc, [-2, 0, -2], [2, 3, 2], thin, {})
    sc.add("glossy box", box([1.0, 0.4, -1.0], [0.8, 0.8, 0.8], GLOSSY, yaw=0.4))
    sc.add("metal sphere", sphere([-1.0, 0.5, 0.9], 0.5, METAL))
    return sc


def closed_room_suns(thin: bool = False) -> Scene:
    """The closed room with three suns outside and no light inside: every texel is dark."""
    sc = closed_room(thin)
    sc.name = "closed room, suns only"
    sc.lights = [
        {"type": "directional", "direction": d, "intensity": 6.0}
        for d in ([0.3, -1.0, 0.45], [0.4, -1.0, 0.3], [-1.0, -0.35, 0.2])
    ]
    return sc


def window_room(thin: bool = False) -> Scene:
    """The +x wall has a window (y 1.0..2.2, z -0.8..0.8); the sun comes in through it."""
    sc = Scene(
        "window room",
        [-0.6, 1.2, 0.3],
        [{"type": "directional", "direction": [-1.0, -0.75, 0.15], "intensity": 5.0}],
        background=SKY,
    )
    lo, hi = [-2, 0, -2], [2, 3, 2]
    room(sc, lo, hi, thin, {}, skip=("+x",))
    for part, plo, phi in (
        ("+x below", [2, 0, -2], [2, 1.0, 2]),
        ("+x above", [2, 2.2, -2], [2, 3, 2]),
        ("+x left", [2, 1.0, -2], [2, 2.2, -0.8]),
        ("+x right", [2, 1.0, 0.8], [2, 2.2, 2]),
    ):
        a, b = list(plo), list(phi)
        a[0], b[0] = 2.0 - 4.0, 2.0  # the slab's interior face is at x = 2 (hi)
        slab(sc, part, a, b, 0, -1, thin, DIFFUSE)
    sc.add("metal sphere", sphere([-0.8, 0.45, -1.0], 0.45, METAL))
    sc.add("glossy box", box([0.6, 0.35, 1.1], [0.7, 0.7, 0.7], GLOSSY, yaw=0.3))
    return sc


def corridor(thin: bool = False) -> Scene:
    """Leg A along +x (x 0..6, z 0..1.5), leg B along +z (x 4.5..6, z 0..6), 2.5 m high: a
    point light at the end of leg B, a spot light over the floor of leg A, the probe in
    leg A, whose walls only the spot and the corner's light reach."""
    sc = Scene(
        "L corridor",
        [1.0, 1.2, 0.75],
        [
            {"type": "point", "position": [5.25, 2.0, 5.2], "intensity": 10.0},
            {
                "type": "spot",
                "position": [2.2, 2.3, 0.75],
                "direction": [0.0, -1.0, 0.0],
                "intensity": 8.0,
                "inner_cone_angle": 0.3,
                "outer_cone_angle": 0.6,
            },
        ],
    )
    h = 2.5
    for name, lo, hi, axis, inward in (
        ("floor", [0, 0, 0], [6, h, 6], 1, 1),
        ("ceiling", [0, 0, 0], [6, h, 6], 1, -1),
        ("south", [0, 0, 0], [6, h, 6], 2, 1),
        ("east", [0, 0, 0], [6, h, 6], 0, -1),
        ("west A", [0, 0, 0], [6, h, 1.5], 0, 1),
        ("north A", [0, 0, 0], [4.5, h, 1.5], 2, -1),
        ("west B", [4.5, 0, 1.5], [6, h, 6], 0, 1),
        ("end B", [4.5, 0, 0], [6, h, 6], 2, -1),
    ):
        slab(sc, name, lo, hi, axis, inward, thin, DIFFUSE)
    sc.add("glossy sphere", sphere([2.2, 0.35, 0.5], 0.35, GLOSSY))
    return sc


def thin_wall(thin: bool = False) -> Scene:
    """A room split at x = 0 by a 0.12 m wall (or a zero-thickness double-sided plane) with
    a doorway (z -0.5..0.5, y 0..2); the point light on the +x side, the probe on the -x."""
    sc = Scene(
        "thin wall",
        [-1.6, 1.2, -1.0],
        [{"type": "point", "position": [1.8, 2.2, 1.0], "intensity": 12.0}],
    )
    room(sc, [-3, 0, -2], [3, 3, 2], thin, {})
    for part, zlo, zhi, ylo, yhi in (
        ("divider -z", -2, -0.5, 0, 3),
        ("divider +z", 0.5, 2, 0, 3),
        ("divider top", -0.5, 0.5, 2, 3),
    ):
        if thin:
            sc.add(
                part,
                {
                    "type": "plane",
                    "center": [0.0, (ylo + yhi) / 2, (zlo + zhi) / 2],
                    "normal": [-1.0, 0.0, 0.0],
                    "size": [zhi - zlo, yhi - ylo],
                    "material": DIFFUSE,
                },
            )
        else:
            sc.add(
                part,
                {
                    "type": "box",
                    "center": [0.0, (ylo + yhi) / 2, (zlo + zhi) / 2],
                    "size": [WALL, yhi - ylo, zhi - zlo],
                    "material": DIFFUSE,
                },
            )
    sc.add("metal sphere", sphere([-1.8, 0.5, 1.0], 0.5, METAL))
    return sc


def spheres_on_plane() -> Scene:
    sc = Scene(
        "spheres on a plane",
        [0.0, 1.0, 0.0],
        [{"type": "directional", "direction": [0.45, -1.0, -0.35], "intensity": 3.0}],
        background=SKY,
    )
    sc.add(
        "ground",
        {
            "type": "plane",
            "center": [0, 0, 0],
            "normal": [0, 1, 0],
            "size": [40, 40],
            "material": DIFFUSE,
        },
    )
    sc.add("diffuse sphere", sphere([0.0, 0.8, -3.0], 0.8, DIFFUSE))
    sc.add("glossy sphere", sphere([2.2, 0.6, -1.0], 0.6, GLOSSY))
    sc.add("metal sphere", sphere([-2.0, 0.7, 1.2], 0.7, METAL))
    return sc


def cornell(thin: bool = False) -> Scene:
    """A coloured Cornell-like box: red -x wall, green +x wall, a point light under the
    ceiling, a tall and a short box."""
    sc = Scene(
        "cornell box",
        [0.0, 1.3, 1.2],
        [{"type": "point", "position": [0.0, 2.6, 0.0], "intensity": 10.0}],
    )
    room(sc, [-1.5, 0, -1.5], [1.5, 3, 1.5], thin, {"-x": RED, "+x": GREEN})
    sc.add("tall box", box([-0.55, 0.9, -0.5], [0.8, 1.8, 0.8], DIFFUSE, yaw=0.35))
    sc.add("short box", box([0.6, 0.4, 0.2], [0.8, 0.8, 0.8], DIFFUSE, yaw=-0.3))
    return sc


THICK: dict[str, Callable[[], Scene]] = {
    "closed-room": closed_room,
    "window-room": window_room,
    "corridor": corridor,
    "thin-wall": thin_wall,
    "spheres": spheres_on_plane,
    "cornell": cornell,
}
# Dark throughout: for the leak columns (no lit texels to compare).
DARK: dict[str, Callable[[], Scene]] = {
    "closed-room-suns": closed_room_suns,
    "closed-room-suns-planes": lambda: closed_room_suns(thin=True),
}
THIN: dict[str, Callable[[], Scene]] = {
    "closed-room-planes": lambda: closed_room(thin=True),
    "window-room-planes": lambda: window_room(thin=True),
    "corridor-planes": lambda: corridor(thin=True),
    "thin-wall-planes": lambda: thin_wall(thin=True),
}
