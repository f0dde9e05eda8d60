"""Soft edges (README "Shadows", "Soft edges"): one bilinear depth-compare tap, so a shadow
edge is a linear ramp one map texel wide. A sphere under a sun straight above casts a disc on
the ground; its edge crosses the +X axis at x = 1, where the map's texel columns run along
the edge. The directional tile spans the caster's 2 m plus a 4-texel margin each side, so a
map texel is 2 / (T - 8) m, and casters are drawn dilated by 2 map texels against leaks
(docs/lighting.md, "Shadow bias"), so the edge sits 2 texels out, at x = 1 + 2 texels. The
probe, just above the ground at the edge, sees the ramp across many of its texels. The
lookup moves each receiver 3 map texels towards the probe, at most half way there (the
same page), so the test maps each receiver to where it is looked up, written here from
that rule: over that coordinate the lit fraction must rise monotonically and linearly over
one map texel, centred on the dilated edge, for two map sizes."""

from __future__ import annotations

import numpy as np
import pytest

from tests.lighting.geometry import hit_plane_y, hit_sphere, texel_directions
from tests.lighting.probe import rgb
from tests.lighting.scenes import SPHERE_CENTRE, SPHERE_RADIUS, sphere_on_ground

MARGIN, DILATE = 4, 2  # map texels: the tile's empty margin, the casters' dilation
VIEW, REACH = 3.0, 0.5  # the lookup's move towards the probe: texels, at most this share
CENTRE, RADIUS = SPHERE_CENTRE, SPHERE_RADIUS
AMBIENT, ALBEDO, N = 0.05, 0.8, 64


def edge(map_size: int) -> float:
    return 1.0 + DILATE * 2.0 / (map_size - 2 * MARGIN)


def request(map_size: int, shadows: bool) -> dict:
    eye = [edge(map_size), 0.35, 0.0]
    return {
        "size": N,
        "layout": "faces",
        "position": eye,
        "scene": {
            **sphere_on_ground([0, -1, 0], shadows, 10.0, AMBIENT, ALBEDO),
            "shadow_map_size": map_size,
        },
    }


def linear(srgb8: np.ndarray) -> np.ndarray:
    v = srgb8 / 255.0
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


@pytest.mark.parametrize("map_size", [16, 32])
def test_a_shadow_edge_is_a_linear_ramp_one_map_texel_wide(map_size: int) -> None:
    texel = 2.0 / (map_size - 2 * MARGIN)
    at = edge(map_size)
    eye = np.array([at, 0.35, 0.0])
    lit = linear(rgb(request(map_size, shadows=False))[3, ..., 1])  # -Y face, green
    shadowed = linear(rgb(request(map_size, shadows=True))[3, ..., 1])
    unlit = AMBIENT * ALBEDO
    d = texel_directions(N)[3]
    t_plane, p = hit_plane_y(eye, d, 0.0, 10.0)
    seen = np.isfinite(t_plane) & (t_plane < hit_sphere(eye, d, CENTRE, RADIUS))
    # A strip along +X, inside the middle of the map's texel row there.
    strip = seen & (np.abs(p[..., 2]) < 0.3 * texel) & (np.abs(p[..., 0] - at) < 1.5 * texel)
    e = eye - p[strip]  # towards the probe; the ground's normal is the light's: no side move
    de = np.linalg.norm(e, axis=-1)
    x = p[..., 0][strip] + e[:, 0] * np.minimum(VIEW * texel, REACH * de) / de
    f = ((shadowed - unlit) / (lit - unlit))[strip]
    order = np.argsort(x)
    x, f = x[order], f[order]
    assert len(x) > 40
    assert np.all(np.diff(f) > -0.04), "the edge is not monotonic"
    ramp = (f > 0.05) & (f < 0.95)
    assert ramp.sum() >= 8, f"{ramp.sum()} texels between shadow and light: a hard edge"
    slope, offset = np.polyfit(x[ramp], f[ramp], 1)
    width = 1.0 / slope
    assert 0.8 * texel < width < 1.2 * texel, (width, texel)
    assert np.abs(offset + slope * x[ramp] - f[ramp]).max() < 0.06, "the ramp is not linear"
    middle = (0.5 - offset) / slope
    # Dilated by 2 texels, a silhouette of sliver triangles grows by 2 to 3 (measured: 2.0 at
    # T = 32, 3.0 at T = 16, where the sphere's rim triangles span less than a texel).
    assert at - 0.25 * texel < middle < at + 1.25 * texel, (middle, at, texel)
    assert np.all(f[x < middle - 0.6 * texel] < 0.03) and np.all(f[x > middle + 0.6 * texel] > 0.97)
