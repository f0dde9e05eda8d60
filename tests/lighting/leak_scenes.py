"""Issue 19, light leaks: interiors built of zero-thickness axis-aligned rectangles (request
planes, a box seen from inside, glTF single-sided quads) or of thick slabs, under a sun, a
point light and a spot light. The reference is numpy: a ray from the probe through each
texel hits the nearest rectangle, and that point is dark where the segment to the light
crosses another rectangle (tests/lighting/geometry.py's conventions)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from renderer.pipeline import SceneSource, render_request
from renderer.validate import validate_request
from tests.lighting.geometry import texel_directions
from tests.readers import levels_from_output

AMBIENT, ALBEDO = 0.04, 0.7
EMISSIVE = (0.6, 0.3, 0.1)
STEP = 1.0 / 255.0  # the leak limit, linear

# Map sizes the API accepts (16 .. CUBEPROBE_MAX_SHADOW_MAP_SIZE's default 4096) from 47
# up: odd sizes and powers of two up to the maximum. Below 47 these rooms span a handful
# of texels and still leak (docs/lighting.md, "Shadow bias", has the figures).
MAP_SIZES = [47, 64, 97, 128, 256, 512, 1024, 2048, 4096]


@dataclass(frozen=True)
class Rect:
    """The rectangle `axis` = `at`, spanning lo..hi on the two other axes (in order)."""

    axis: int
    at: float
    lo: tuple[float, float]
    hi: tuple[float, float]
    inward: int = 1  # the sign of its normal along `axis` (which side it faces)

    def others(self) -> tuple[int, int]:
        a, b = [k for k in range(3) if k != self.axis]
        return a, b

    def plane(self) -> dict[str, Any]:
        """As a request plane (README: width along normalize(Y x n), height along n x u)."""
        a, b = self.others()
        centre = [0.0, 0.0, 0.0]
        centre[self.axis] = self.at
        centre[a] = (self.lo[0] + self.hi[0]) / 2
        centre[b] = (self.lo[1] + self.hi[1]) / 2
        ext = {a: self.hi[0] - self.lo[0], b: self.hi[1] - self.lo[1]}
        normal = [0.0, 0.0, 0.0]
        normal[self.axis] = float(self.inward)
        size = [ext[k] for k in ((2, 1), (0, 2), (0, 1))[self.axis]]
        return {
            "type": "plane",
            "center": centre,
            "normal": normal,
            "size": size,
            "material": {"color": [ALBEDO] * 3, "roughness": 1.0},
        }

    def corners(self) -> np.ndarray:
        """(4, 3) corners, wound counter-clockwise seen from the side it faces."""
        a, b = self.others()
        out = np.zeros((4, 3))
        out[:, self.axis] = self.at
        uv = [(0, 0), (1, 0), (1, 1), (0, 1)]
        for i, (u, v) in enumerate(uv):
            out[i, a] = (self.lo[0], self.hi[0])[u]
            out[i, b] = (self.lo[1], self.hi[1])[v]
        n = np.cross(out[1] - out[0], out[2] - out[0])
        return out if n[self.axis] * self.inward > 0 else out[::-1].copy()


def box_rects(lo: np.ndarray, hi: np.ndarray) -> list[Rect]:
    """The six inward faces of the box lo..hi."""
    out = []
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        for side, inward in ((lo, 1), (hi, -1)):
            out.append(Rect(axis, float(side[axis]), (lo[a], lo[b]), (hi[a], hi[b]), inward))
    return out


@dataclass
class Scene:
    """Rectangles (what the reference traces), the request objects that model them, the
    lights and where the probe stands."""

    name: str
    rects: list[Rect]
    eyes: list[list[float]]
    objects: list[dict[str, Any]] = field(default_factory=list)

    def request(
        self, light: dict[str, Any] | None, eye: list[float], n: int, map_size: int, bounces: int
    ) -> dict[str, Any]:
        objects = self.objects or [r.plane() for r in self.rects]
        scene: dict[str, Any] = {
            "background": {"type": "color", "color": [20.0, 20.0, 20.0]},
            "ambient": [AMBIENT] * 3,
            "bounces": bounces,
            "shadow_map_size": map_size,
            "lights": [light] if light else [],
            "objects": objects,
        }
        return {"size": n, "position": eye, "format": "ktx2", "pixel": "rgba16f", "scene": scene}


ROOM_LO, ROOM_HI = np.array([-3.0, 0.0, -2.5]), np.array([3.0, 3.0, 2.5])
ROOM_EYES = [[-2.4, 0.5, 1.9], [2.3, 2.5, -1.8], [0.2, 1.4, 0.3]]


def room() -> Scene:
    """A closed room of six inward request planes."""
    return Scene("planes room", box_rects(ROOM_LO, ROOM_HI), ROOM_EYES)


def box_room() -> Scene:
    """The same room as one request box, seen from inside."""
    box = {
        "type": "box",
        "center": ((ROOM_LO + ROOM_HI) / 2).tolist(),
        "size": (ROOM_HI - ROOM_LO).tolist(),
        "material": {"color": [ALBEDO] * 3, "roughness": 1.0},
    }
    return Scene("box room", box_rects(ROOM_LO, ROOM_HI), ROOM_EYES, [box])


def wall_slabs(lo: np.ndarray, hi: np.ndarray, wall: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, size) of the six slabs `wall` thick just outside the box lo..hi."""
    out = []
    c, s = (lo + hi) / 2, hi - lo
    for axis in range(3):
        for sign in (-1, 1):
            size = s + 2 * wall
            size[axis] = wall
            centre = c.copy()
            centre[axis] += sign * (s[axis] + wall) / 2
            out.append((centre, size))
    return out


def thick_room(wall: float = 0.12) -> Scene:
    """The room with six slabs `wall` thick outside it (the reference traces their inner
    faces: nothing inside sees the rest)."""
    material = {"color": [ALBEDO] * 3, "roughness": 1.0}
    slabs = [
        {"type": "box", "center": c.tolist(), "size": z.tolist(), "material": material}
        for c, z in wall_slabs(ROOM_LO, ROOM_HI, wall)
    ]
    return Scene("thick room", box_rects(ROOM_LO, ROOM_HI), ROOM_EYES, slabs)


def partition() -> Scene:
    """The room split at x = 0.5 by a zero-thickness wall; the half x < 0.5 has no ceiling
    (a sun shines into it) and holds the point and spot lights; the probe is in the other."""
    rects = [r for r in box_rects(ROOM_LO, ROOM_HI) if not (r.axis == 1 and r.inward < 0)]
    rects.append(Rect(1, 3.0, (0.5, -2.5), (3.0, 2.5), -1))  # the closed half's ceiling
    rects.append(Rect(0, 0.5, (0.0, -2.5), (3.0, 2.5), 1))  # the wall, facing the dark half
    return Scene("thin wall", rects, [[2.4, 0.5, 1.9], [1.0, 2.5, -2.0], [1.6, 1.4, 0.2]])


def corridor() -> Scene:
    """An L of 2 m corridors 2.5 m high: leg A along x (0..8, z 0..2), leg B along z
    (x 6..8, z 0..10); the lights are at A's far end, the probe down leg B."""
    h = 2.5
    rects = [
        Rect(1, 0.0, (0, 0), (8, 2), 1), Rect(1, 0.0, (6, 2), (8, 10), 1),
        Rect(1, h, (0, 0), (8, 2), -1), Rect(1, h, (6, 2), (8, 10), -1),
        Rect(2, 0.0, (0, 0), (8, h), 1), Rect(0, 0.0, (0, 0), (h, 2), 1),
        Rect(2, 2.0, (0, 0), (6, h), -1), Rect(0, 6.0, (0, 2), (h, 10), 1),
        Rect(0, 8.0, (0, 0), (h, 10), -1), Rect(2, 10.0, (6, 0), (8, h), -1),
    ]  # fmt: skip
    return Scene("corridor", rects, [[7.0, 1.2, 9.4], [6.4, 0.4, 6.0], [7.6, 2.2, 4.0]])


# Lights: travel directions of suns (none straight down: the joints are what leaks), and
# point and spot lights, each where the scene needs it.
SUNS = [[0.4, -1.0, 0.3], [-1.0, -0.35, 0.2], [0.2, -0.5, -1.0], [0.05, -1.0, 0.02]]


def sun(travel: list[float]) -> dict[str, Any]:
    return {"type": "directional", "direction": travel, "intensity": 50.0}


def point(at: list[float]) -> dict[str, Any]:
    return {"type": "point", "position": at, "intensity": 400.0}


def spot(at: list[float], aim: list[float]) -> dict[str, Any]:
    return {
        "type": "spot",
        "position": at,
        "direction": aim,
        "intensity": 400.0,
        "inner_cone_angle": 0.5,
        "outer_cone_angle": 1.0,
    }


def lights_for(scene: Scene) -> list[dict[str, Any]]:
    """The lights a scene is tried under: outside a closed room, inside the lit half."""
    if scene.name == "corridor":
        return [point([1.0, 2.0, 1.0]), spot([0.5, 2.2, 1.0], [1.0, -0.3, 0.2])]
    if scene.name == "thin wall":
        return [
            *(sun(s) for s in SUNS),
            point([-1.5, 2.0, 0.3]),
            spot([-2.5, 2.5, 0.0], [1.0, -0.4, 0.3]),
        ]
    return [
        *(sun(s) for s in SUNS),
        point([-4.5, 4.0, 3.5]),
        spot([-5.0, 4.5, 3.0], [1.0, -0.8, -0.6]),
    ]


def trace(rects: list[Rect], o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance, rectangle index) of the first hit of rays o + t d (inf, -1: none)."""
    best = np.full(d.shape[:-1], np.inf)
    which = np.full(d.shape[:-1], -1)
    for i, r in enumerate(rects):
        t, inside = _hit(r, o, d)
        closer = inside & (t < best)
        best, which = np.where(closer, t, best), np.where(closer, i, which)
    return best, which


def _hit(r: Rect, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, b = r.others()
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (r.at - o[..., r.axis]) / d[..., r.axis]
    p = o + np.where(np.isfinite(t), t, 0.0)[..., None] * d
    inside = np.isfinite(t) & (t > 0)
    inside &= (p[..., a] > r.lo[0]) & (p[..., a] < r.hi[0])
    inside &= (p[..., b] > r.lo[1]) & (p[..., b] < r.hi[1])
    return t, inside


def reached(rects: list[Rect], p: np.ndarray, own: np.ndarray, light: dict[str, Any]) -> Any:
    """Whether the light reaches each point p (on rectangle `own`, -1: none): it is on
    the side the rectangle faces and no other rectangle crosses the segment to it."""
    if light["type"] == "directional":
        to = -np.asarray(light["direction"], float) / np.linalg.norm(light["direction"])
        seg = np.broadcast_to(to * 1e4, p.shape)
    else:
        seg = np.asarray(light["position"], float) - p
    axis = np.array([r.axis for r in rects] + [0])[own]
    facing = np.array([r.inward for r in rects] + [0])[own]
    ok = facing * np.take_along_axis(seg, axis[..., None], axis=-1)[..., 0] > 0
    for i, r in enumerate(rects):
        t, inside = _hit(r, p, seg)
        ok &= ~(inside & (t < 1.0) & (own != i))
    return ok


def reference_dark(scene: Scene, light: dict[str, Any], eye: list[float], n: int) -> Any:
    """Texels that see a rectangle the light cannot reach, judged at texel offsets of up
    to 2 texels (texels near a true shadow edge are left out)."""
    o = np.asarray(eye, float)
    out = None
    for dx in np.linspace(-2, 2, 5):
        for dy in np.linspace(-2, 2, 5):
            d = texel_directions(n, (dx, dy))
            t, which = trace(scene.rects, o, d)
            p = o + np.where(np.isfinite(t), t, 0.0)[..., None] * d
            dark = (which >= 0) & ~reached(scene.rects, p, which, light)
            out = dark if out is None else out & dark
    assert out is not None
    return out


def linear(req: dict[str, Any], scenes: SceneSource | None = None) -> np.ndarray:
    """(6, n, n, 3) linear radiance of an rgba16f KTX2 render."""
    data = render_request(validate_request(req), scenes).data
    (level,) = levels_from_output("ktx2", "", data)
    return level[..., :3].astype(np.float64)


def excess(lit: np.ndarray, dark_reference: np.ndarray, judged: np.ndarray) -> tuple[float, int]:
    """(max excess over the reference, texels more than STEP above it) over judged texels."""
    over = (lit - dark_reference).max(axis=-1)[judged]
    return float(over.max(initial=0.0)), int((over > STEP).sum())
