"""Issue 19: sky light and one bounce against Mitsuba 3's path integrator (tests/reference),
at the texel centres of a subset of texels, two independent seeds each (their difference
states the reference's noise).

They pin the issue's targets for the irradiance volume (renderer/skylight/volume.py): direct
+ sky within 2% and direct + one bounce within 10% mean relative error over lit texels off
edges (edge texels printed separately), every surface's bounce light within 1.3x. The
reference noise is stated and bounded (under 6% a texel, about 2% for the sky and 4% for
the bounce here, of which the mean relative error carries part). Before the volume: sky
4.7%, bounce 16.1%, the floor 2.44x and the ceiling 0.54x.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from tests.reference.compare import errors, noise, per_object, service, subset
from tests.reference.render import Direct, direct, path
from tests.reference.scenes import Scene, cornell, spheres_on_plane

N = 16
SPP = 192  # per seed; two seeds
TEXELS = 128  # off edges, plus a quarter of that on edges


@dataclass
class Case:
    scene: Scene
    ref: Direct  # the noise-free direct light, the hit and edge masks
    a: np.ndarray  # two path-traced renders, independent seeds
    b: np.ndarray
    ours: np.ndarray
    ours_direct: np.ndarray

    @property
    def traced(self) -> np.ndarray:
        return (self.a + self.b) / 2


def _case(scene: Scene, bounces: int, lights: bool, depth: int) -> Case:
    ref = direct(scene.request(N), N)
    tex = subset(ref.hit & ~ref.edge, TEXELS) | subset(ref.hit & ref.edge, TEXELS // 4)
    req = scene.request(N, bounces=bounces, sky_light=1.0)
    a, _ = path(req, N, SPP, 1, depth, lights=lights, texels=tex)
    b, _ = path(req, N, SPP, 2, depth, lights=lights, texels=tex)
    ours, _ = service(req)
    ours_direct, _ = service(scene.request(N))
    return Case(scene, ref, a, b, ours, ours_direct)


@pytest.fixture(scope="module")
def sky() -> Case:
    """Spheres on a plane under sun and sky, `bounces: 0`: the sky term alone is traced
    (depth 2, the sun left out: the direct reference has it without noise)."""
    return _case(spheres_on_plane(), bounces=0, lights=False, depth=2)


@pytest.fixture(scope="module")
def bounce() -> Case:
    """The Cornell-like box with its point light, the defaults (`bounces: 1`) against
    depth 3 (direct light plus one indirect bounce)."""
    return _case(cornell(), bounces=1, lights=True, depth=3)


def test_reference_noise_is_small_enough_to_measure(sky: Case, bounce: Case) -> None:
    for case in (sky, bounce):
        off_edge = case.ref.hit & ~case.ref.edge
        assert noise(case.a, case.b, off_edge) < 0.06  # per texel, of the two seeds' mean


def test_sky_light_error_is_bounded(sky: Case) -> None:
    total = sky.ref.rgb + sky.traced
    e = errors(sky.ours, total, sky.ref.hit, sky.ref.edge)
    print(f"sky: {e.row()}")
    assert e.mre < 0.02, f"direct + sky: {100 * e.mre:.2f}% mean relative error"
    # each object's sky light in total (the noise averages out over its texels)
    traced = np.isfinite(sky.traced)
    ours_sky = per_object(
        np.where(traced, sky.ours - sky.ours_direct, np.nan), sky.ref.obj, sky.scene.names
    )
    ref_sky = per_object(sky.traced, sky.ref.obj, sky.scene.names)
    ratios = {k: ours_sky[k] / v for k, v in ref_sky.items()}
    print("sky light per object, ours / Mitsuba:", {k: round(r, 3) for k, r in ratios.items()})
    for name, r in ratios.items():
        assert 1 / 1.1 < r < 1.1, (name, r)


def test_bounce_light_error_is_bounded(bounce: Case) -> None:
    e = errors(bounce.ours, bounce.traced, bounce.ref.hit, bounce.ref.edge)
    print(f"bounce: {e.row()}")
    assert e.mre < 0.10, f"direct + one bounce: {100 * e.mre:.2f}% mean relative error"
    traced = np.isfinite(bounce.traced)
    ours_b = per_object(
        np.where(traced, bounce.ours - bounce.ours_direct, np.nan),
        bounce.ref.obj,
        bounce.scene.names,
    )
    ref_b = per_object(bounce.traced - bounce.ref.rgb, bounce.ref.obj, bounce.scene.names)
    ratios = {k: ours_b[k] / v for k, v in ref_b.items() if v > 0}
    print("bounce light per surface, ours / Mitsuba:", {k: round(r, 2) for k, r in ratios.items()})
    assert len(ratios) >= 6
    for name, r in ratios.items():  # before the volume 0.54 (ceiling) to 2.44 (floor)
        assert 1 / 1.3 < r < 1.3, (name, r)
