"""The reference scenes (issue 19) as cubeprobe requests, each with a name per object.

Walls are boxes 0.12 m thick outside the interior (`thin=False`) or zero-thickness planes on
the interior's faces, facing in (`thin=True`, how most glTF interiors are modelled).
Ambient is 0 (a flat extra term no path tracer has); spheres get 128 x 64 segments so that
the tessellation stays close to Mitsuba's analytic sphere.
"""

from __future__ import annotations

from collections.abc import Callable

from tests.reference.building import DIFFUSE, WALL, Scene, box, room, slab, sphere

RED = {"color": [0.7, 0.12, 0.1], "roughness": 1.0, "metallic": 0.0}
GREEN = {"color": [0.12, 0.6, 0.15], "roughness": 1.0, "metallic": 0.0}
GLOSSY = {"color": [0.2, 0.35, 0.7], "roughness": 0.3, "metallic": 0.0}
METAL = {"color": [0.95, 0.7, 0.4], "roughness": 0.35, "metallic": 1.0}
SKY = [0.5, 0.7, 1.0]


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
