"""Issue 19: sky light and one bounce against Mitsuba 3's path integrator (tests/reference),
at the texel centres of a subset of texels, two independent seeds each (their difference
states the reference's noise).

These pin what holds today, with margin, not the issue's targets (sky within 2%, bounce
within 10% and every surface within 1.3x: the next step's). Today's figures are the bench's
(`python -m bench --only lighting-ref`, docs/lighting.md): the sky a few percent off, the
Cornell box's bounce light 2.4x too bright on the floor and 0.6x on the ceiling.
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
    assert e.mre < 0.10, f"direct + sky: {100 * e.mre:.2f}% mean relative error"
    # each object's sky light in total (the noise averages out over its texels)
    traced = np.isfinite(sky.traced)
    ours_sky = per_object(
        np.where(traced, sky.ours - sky.ours_direct, np.nan), sky.ref.obj, sky.scene.names
    )
    ref_sky = per_object(sky.traced, sky.ref.obj, sky.scene.names)
    for name, value in ref_sky.items():
        assert 0.7 < ours_sky[name] / value < 1.4, (name, ours_sky[name] / value)


def test_bounce_light_error_is_bounded(bounce: Case) -> None:
    e = errors(bounce.ours, bounce.traced, bounce.ref.hit, bounce.ref.edge)
    print(f"bounce: {e.row()}")
    assert e.mre < 0.30, f"direct + one bounce: {100 * e.mre:.2f}% mean relative error"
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
    for name, r in ratios.items():  # today 0.57 (ceiling) to 2.4 (floor); target 1/1.3..1.3
        assert 1 / 3 < r < 3, (name, r)
