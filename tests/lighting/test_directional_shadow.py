"""Issue 10, shadows: a sphere resting on a plane under one directional light. Texels that
see the plane inside the analytic shadow ellipse read the unlit (ambient) value, those
outside read the lit value of the same probe without shadows, but within 2 texels of the
ellipse's edge (every offset of up to 2 texels must agree)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.lighting.geometry import (
    hit_plane_y,
    hit_sphere,
    segment_hits_sphere,
    srgb8,
    stable_classes,
    texel_directions,
)
from tests.lighting.probe import rgb
from tests.lighting.scenes import SPHERE_CENTRE, SPHERE_RADIUS, sphere_on_ground

EYE = np.array([-2.0, 2.5, 2.5])
CENTRE, RADIUS = SPHERE_CENTRE, SPHERE_RADIUS
HALF = 10.0
TRAVEL = np.array([0.5, -1.0, 0.3]) / np.linalg.norm([0.5, -1.0, 0.3])
AMBIENT, ALBEDO = 0.05, 0.8


def request(n: int, samples: int, shadows: bool) -> dict:
    return {
        "size": n,
        "samples": samples,
        "layout": "faces",
        "position": EYE.tolist(),
        "scene": sphere_on_ground(TRAVEL.tolist(), shadows, HALF, AMBIENT, ALBEDO),
    }


def classify(n: int, offset: tuple[float, float]) -> np.ndarray:
    """Per texel: 0 not the plane, 1 plane in sunlight, 2 plane in the sphere's shadow."""
    d = texel_directions(n, offset)
    t_plane, p = hit_plane_y(EYE, d, 0.0, HALF)
    t_sphere = hit_sphere(EYE, d, CENTRE, RADIUS)
    on_plane = np.isfinite(t_plane) & (t_plane < t_sphere)
    shadowed = segment_hits_sphere(p, p - 1e3 * TRAVEL, CENTRE, RADIUS)
    return np.where(on_plane, np.where(shadowed, 2, 1), 0)


@pytest.mark.parametrize(("n", "samples"), [(64, 1), (128, 1), (128, 4)])
def test_plane_in_the_shadow_ellipse_reads_ambient(n: int, samples: int) -> None:
    lit = rgb(request(n, samples, shadows=False))
    shadowed = rgb(request(n, samples, shadows=True))
    cls = stable_classes(classify, n)
    inside, outside = cls == 2, cls == 1
    assert inside.sum() > 40 and outside.sum() > 200  # the check has something to check
    unlit = srgb8(AMBIENT * ALBEDO)
    assert np.abs(shadowed[inside] - unlit).max() <= 1
    assert np.abs(lit[inside] - unlit).min() > 20  # the sun does reach there unshadowed
    assert np.abs(shadowed[outside] - lit[outside]).max() <= 1


def sphere_classes(
    eye: np.ndarray, travel: np.ndarray, n: int, offset: tuple[float, float]
) -> np.ndarray:
    """Per texel: 0 not the sphere, 1 the sphere turned well towards the light (n.l > 0.2),
    2 the rest of the sphere."""
    d = texel_directions(n, offset)
    t_sphere = hit_sphere(eye, d, CENTRE, RADIUS)
    t_plane, _ = hit_plane_y(eye, d, 0.0, HALF)
    seen = np.isfinite(t_sphere) & (t_sphere < t_plane)
    normal = (eye + np.where(seen, t_sphere, 0.0)[..., None] * d - CENTRE) / RADIUS
    facing = normal @ -travel > 0.2
    return np.where(seen, np.where(facing, 1, 2), 0)


def test_the_lit_side_of_the_sphere_has_no_acne() -> None:
    """The sphere is a receiver and a caster of the same map: where it faces the sun, the
    slope-scaled offset keeps it clear of its own depth (its ground is never in the map)."""
    n = 64
    lit = rgb(request(n, 1, shadows=False))
    shadowed = rgb(request(n, 1, shadows=True))
    cls = stable_classes(lambda m, off: sphere_classes(EYE, TRAVEL, m, off), n)
    facing = cls == 1
    assert facing.sum() > 100
    assert np.abs(shadowed[facing] - lit[facing]).max() <= 1


def test_a_ground_lit_from_below_shadows_what_is_above() -> None:
    """With the light under the ground, the ground is the caster: the sphere's underside,
    turned to the light, reads the ambient value only (the map must not leave the ground
    out, as it does for a sun above it)."""
    n = 64
    up = TRAVEL * np.array([1.0, -1.0, 1.0])
    eye = np.array([-2.5, 0.4, -1.5])  # low, on the side the light comes from
    req = request(n, 1, shadows=True)
    req["position"] = eye.tolist()
    req["scene"]["lights"][0]["direction"] = up.tolist()
    req["scene"]["objects"][0]["material"] = {"color": [ALBEDO] * 3, "roughness": 1.0}
    got = rgb(req)
    req["scene"]["lights"][0]["shadows"] = False
    unshadowed = rgb(req)
    cls = stable_classes(lambda m, off: sphere_classes(eye, up, m, off), n)
    facing = cls == 1
    assert facing.sum() > 20
    assert np.abs(unshadowed[facing] - srgb8(AMBIENT * ALBEDO)).min() > 20  # it is lit
    assert np.abs(got[facing] - srgb8(AMBIENT * ALBEDO)).max() <= 1


def test_the_plane_beyond_the_casters_fit_reads_lit() -> None:
    """The tile covers the sphere, not the plane: plane texels far beyond it are looked up
    clamped onto the tile's empty margin, and read the lit value (a small map, where the
    margin is most of what keeps the sphere off the tile's edge)."""
    n = 64
    lit = rgb(request(n, 1, shadows=False))
    req = request(n, 1, shadows=True)
    req["scene"]["shadow_map_size"] = 32
    shadowed = rgb(req)
    cls = classify(n, (0.0, 0.0))
    d = texel_directions(n)
    _, p = hit_plane_y(EYE, d, 0.0, HALF)
    far = (cls == 1) & (np.hypot(p[..., 0], p[..., 2]) > 4.0)
    assert far.sum() > 500
    assert np.abs(shadowed[far] - lit[far]).max() <= 1
