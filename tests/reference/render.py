"""Six 90-degree faces (seam "none") from the probe point, one ray through each texel centre
(README "Conventions"), traced by Mitsuba 3:

- `direct`: noise-free direct light from the request's delta lights: the first hit by
  `scene.ray_intersect`, each light evaluated here (KHR_lights_punctual's range window and
  spot cone, as the README gives them), its visibility by a shadow ray (`scene.ray_test`),
  the surface's response by the BSDF's `eval`; plus ambient times the base colour and
  emissive (README "Shading").
- `path`: Mitsuba's `path` integrator at the texel-centre rays, `spp` samples each.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mitsuba as mi
import numpy as np

from tests.lighting.geometry import FACES
from tests.reference.mitsuba_scene import load, material, object_index


def texel_directions(n: int) -> np.ndarray:
    """(6, n, n, 3) unit directions of texel centres with seam 'none'."""
    c = 2.0 * (np.arange(n) + 0.5) / n - 1.0
    sc, tc = c[None, :, None], c[:, None, None]
    d = FACES[:, None, None, 0] + sc[None] * FACES[:, None, None, 1]
    d = d + tc[None] * FACES[:, None, None, 2]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@dataclass
class Direct:
    rgb: np.ndarray  # (6, n, n, 3) linear radiance, 0 where no geometry
    hit: np.ndarray  # (6, n, n) the texel sees geometry
    obj: np.ndarray  # (6, n, n) the request object it sees (-1: none)
    edge: np.ndarray  # (6, n, n) within one texel of a silhouette or a shadow edge
    shadowed: np.ndarray  # (6, n, n) geometry that no light reaches (every light occluded)
    seconds: float


def _light_sample(light: dict, p: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """(unit direction to the light, distance or inf, irradiance at p normal to it)."""
    color = np.asarray(light.get("color", [1, 1, 1]), float) * float(light.get("intensity", 1))
    if light["type"] == "directional":
        d = -np.asarray(light["direction"], float)
        return d / np.linalg.norm(d), math.inf, color
    to = np.asarray(light["position"], float) - p
    d2 = max(float(to @ to), 1e-8)
    wl = to / math.sqrt(d2)
    rng = light.get("range")
    w = 1.0 if rng is None else min(max(1.0 - (d2 / rng**2) ** 2, 0.0), 1.0)
    e = color * w * w / d2
    if light["type"] == "spot":
        axis = np.asarray(light["direction"], float)
        axis /= np.linalg.norm(axis)
        c_out = math.cos(light.get("outer_cone_angle", math.pi / 4))
        c_in = math.cos(light.get("inner_cone_angle", 0.0))
        t = (float(-wl @ axis) - c_out) / max(c_in - c_out, 0.001)
        e = e * min(max(t, 0.0), 1.0) ** 2
    return wl, math.sqrt(d2), e


def direct(req: dict, n: int) -> Direct:
    """The noise-free direct-light reference of a request's scene at face size n."""
    t0 = time.perf_counter()
    scene = load(req, lights=False, sky=False)
    sc = req["scene"]
    lights = sc.get("lights", [])
    ambient = np.asarray(sc.get("ambient", [0.03] * 3), float)
    exposure = float(req.get("exposure", 1.0))
    eye = np.asarray(req.get("position", [0, 0, 0]), float)
    dirs = texel_directions(n)
    rgb = np.zeros((6, n, n, 3))
    obj = np.full((6, n, n), -1)
    normal = np.zeros((6, n, n, 3))
    vis = np.zeros((6, n, n, max(1, len(lights))), bool)
    ctx = mi.BSDFContext()
    for f, j, i in np.ndindex(6, n, n):
        ray = mi.Ray3f(mi.Point3f(*eye), mi.Vector3f(*dirs[f, j, i]))
        si = scene.ray_intersect(ray)
        k = object_index(si)
        if k < 0:
            continue
        obj[f, j, i] = k
        normal[f, j, i] = np.array(si.sh_frame.n)
        mat = material(sc["objects"][k])
        p = np.array(si.p)
        lo = ambient * np.asarray(mat["color"], float)
        for li, light in enumerate(lights):
            wl, dist, e = _light_sample(light, p)
            if not e.any():
                continue
            w = mi.Vector3f(*wl)
            shadow = (
                si.spawn_ray(w)
                if math.isinf(dist)
                else si.spawn_ray_to(mi.Point3f(*(p + wl * dist)))
            )
            if light.get("shadows", True) and scene.ray_test(shadow):
                continue
            vis[f, j, i, li] = True
            lo = lo + np.array(si.bsdf().eval(ctx, si, si.to_local(w))) * e
        rgb[f, j, i] = exposure * (lo + np.asarray(mat["emissive"], float))
    hit = obj >= 0
    shadowed = hit & ~vis.any(-1)
    return Direct(rgb, hit, obj, edges(obj, normal, vis), shadowed, time.perf_counter() - t0)


def edges(obj: np.ndarray, normal: np.ndarray, vis: np.ndarray) -> np.ndarray:
    """Texels with a neighbour (3x3, within the face) on another object (a silhouette), across
    a crease (a box's edge: normals 45 degrees or more apart) or with another set of lights
    in view (a shadow edge). The scenes' objects are convex, so nothing else hides itself."""
    out = np.zeros(obj.shape, bool)
    n = obj.shape[1]
    pad = ((0, 0), (1, 1), (1, 1))
    o = np.pad(obj, pad, mode="edge")
    nr = np.pad(normal, (*pad, (0, 0)), mode="edge")
    v = np.pad(vis, (*pad, (0, 0)), mode="edge")
    for dj in (-1, 0, 1):
        for di in (-1, 0, 1):
            sl = (slice(None), slice(1 + dj, 1 + dj + n), slice(1 + di, 1 + di + n))
            out |= o[sl] != obj
            out |= np.abs(np.einsum("fjik,fjik->fji", nr[sl], normal)) < 0.7
            out |= (v[sl] != vis).any(-1)
    return out & (obj >= 0)


def path(
    req: dict,
    n: int,
    spp: int,
    seed: int,
    max_depth: int,
    lights: bool = True,
    texels: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """(6, n, n, 3) mean radiance of Mitsuba's path integrator through the texel centres
    (the colour background and, with `lights`, the lights as emitters; no Russian
    roulette), and its seconds. max_depth 2 is direct light, 3 adds one indirect bounce.
    Only the texels in `texels` (a (6, n, n) mask; all by default) are traced, the rest NaN:
    the suite spends its samples on a subset, where the noise per texel is what counts."""
    t0 = time.perf_counter()
    scene = load(req, lights=lights)
    integ = mi.load_dict({"type": "path", "max_depth": max_depth, "rr_depth": 1 << 20})
    sampler = mi.load_dict({"type": "independent", "sample_count": spp})
    eye = mi.Point3f(*req.get("position", [0, 0, 0]))
    dirs = texel_directions(n)
    out = np.full((6, n, n, 3), np.nan)
    exposure = float(req.get("exposure", 1.0))
    for idx, (f, j, i) in enumerate(np.ndindex(6, n, n)):
        if texels is not None and not texels[f, j, i]:
            continue
        sampler.seed(seed * 1_000_003 + idx, spp)
        ray = mi.Ray3f(eye, mi.Vector3f(*dirs[f, j, i]))
        acc = mi.Color3f(0.0)
        for _ in range(spp):
            value, _valid, _aov = integ.sample(scene, sampler, ray)
            acc += value
            sampler.advance()
        out[f, j, i] = np.array(acc) / spp
    return exposure * out, time.perf_counter() - t0
