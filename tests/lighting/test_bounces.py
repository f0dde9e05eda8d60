"""Issue 10, bounces: a mirror facing a red emissive wall shows red after one bounce and not
with `bounces: 0`; each bounce's environment is built once per renderer and reused by a
request with more bounces; sky-lit and bounced probes keep the seam guarantee at every
level and sample count; the fields are validated; a scene with nothing to light or
`sky_light: 0` builds no environment at all."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from renderer.pipeline import render_request
from renderer.render.face_render import get_renderer
from renderer.skylight.chain import SKY_MASK
from renderer.validate import error_lines, validate_request
from tests.lighting.test_sky_light import linear_faces
from tests.readers import levels_from_output
from tests.scenes import edge_scene
from tests.test_seams import edge_steps

MIRROR = {"color": [1, 1, 1], "roughness": 0.0, "metallic": 1.0}
RED = {"color": [0, 0, 0], "emissive": [1.0, 0.0, 0.0]}
PZ, NZ = 4, 5  # face indices


def hall(bounces: int, n: int = 32) -> dict[str, Any]:
    """A mirror 2 m in front of the probe (-Z), a red emissive wall 3 m behind it (+Z),
    under a dim blue sky."""
    return {
        "size": n,
        "scene": {
            "background": {"type": "color", "color": [0.0, 0.0, 0.05]},
            "ambient": [0, 0, 0],
            "bounces": bounces,
            "objects": [
                {
                    "type": "plane",
                    "center": [0, 0, -2],
                    "normal": [0, 0, 1],
                    "size": [8, 8],
                    "material": MIRROR,
                },
                {
                    "type": "plane",
                    "center": [0, 0, 3],
                    "normal": [0, 0, -1],
                    "size": [8, 8],
                    "material": RED,
                },
            ],
        },
    }


def centre(face: np.ndarray) -> np.ndarray:
    n = face.shape[0]
    return face[n // 2 - 2 : n // 2 + 2, n // 2 - 2 : n // 2 + 2].reshape(-1, 3)


def test_mirror_shows_the_red_wall_after_one_bounce() -> None:
    zero = linear_faces(hall(0))
    one = linear_faces(hall(1))
    # Straight behind the probe, the wall itself: red either way.
    assert (centre(zero[PZ])[:, 0] > 0.9).all() and (centre(one[PZ])[:, 0] > 0.9).all()
    # In the mirror, bounce 0 sees the wall drawn black in the sky mask; bounce 1 sees it.
    assert centre(zero[NZ])[:, 0].max() < 0.02
    red = centre(one[NZ])
    assert (red[:, 0] > 0.9).all() and (red[:, 1:] < 0.02).all()


def test_more_bounces_reuse_the_earlier_ones() -> None:
    history = get_renderer().environments.history
    history.clear()
    body = hall(1, 16)
    body["scene"]["ambient"] = [0.0123, 0, 0]  # a scene no other test renders
    linear_faces(body)
    first = list(history)
    # the sky mask (its distances place the irradiance volume), then bounce 1's environment
    # (the bounce-0 probe, lit by that sky mask)
    built = [key for key, h in first if h == "miss"]
    assert len(built) == 2 and built[0] == first[0][0]
    assert built[0].startswith(SKY_MASK) and not built[1].startswith(SKY_MASK)
    history.clear()
    body["scene"]["bounces"] = 2
    linear_faces(body)
    # Only bounce 2's environment (the bounce-1 probe) is new: the chain under it is cached.
    new = [key for key, h in history if h == "miss"]
    assert len(new) == 1 and new[0] not in built
    assert all((key, "hit") in history for key in built)
    history.clear()
    linear_faces(body)  # the same request again: the sky mask and the environment, hits
    assert [h for _, h in history] == ["hit", "hit"] and history[1][0] == new[0]


def test_nothing_to_light_builds_no_environment() -> None:
    history = get_renderer().environments.history
    history.clear()
    linear_faces({"size": 16, "scene": {"background": {"type": "direction"}, "bounces": 3}})
    lit = hall(3, 16)
    lit["scene"]["sky_light"] = 0.0
    dark = linear_faces(lit)
    assert not history
    assert centre(dark[NZ]).max() < 1e-3  # the mirror reflects nothing without sky light


def seam_levels(samples: int, pixel: str, bounces: int, sky_light: float) -> list[np.ndarray]:
    scene = edge_scene(5)
    for i, obj in enumerate(scene["objects"]):
        if i % 3 == 0:  # some metals, which show the environment sharply
            obj["material"].update(metallic=1.0, roughness=0.1)
    scene.update(background={"type": "direction"}, bounces=bounces, sky_light=sky_light)
    body = {"size": 32, "format": "ktx2", "pixel": pixel, "mipmaps": True, "samples": samples}
    req = validate_request({**body, "scene": scene})
    return levels_from_output("ktx2", "", render_request(req).data)


@pytest.mark.parametrize("samples", [1, 4])
@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
@pytest.mark.parametrize("bounces", [0, 1])
def test_sky_lit_and_bounced_edges_are_shared_at_every_level(
    samples: int, pixel: str, bounces: int
) -> None:
    lit = seam_levels(samples, pixel, bounces, 1.0)
    assert len(lit) == 6
    for level in lit:
        if level.shape[1] == 1:
            assert (level == level[0]).all()
            continue
        assert edge_steps(level) == 0.0, level.shape
    unlit = seam_levels(samples, pixel, bounces, 0.0)[0].astype(np.float64)
    changed = np.abs(lit[0].astype(np.float64) - unlit).max(axis=-1) > 0
    assert changed.mean() > 0.05


def test_defaults() -> None:
    scene = validate_request({}).scene
    assert (scene.sky_light, scene.bounces) == (1.0, 1)


@pytest.mark.parametrize("bounces", [4, -1, 1.5, "1", True])
def test_bounces_out_of_range(bounces: Any) -> None:
    with pytest.raises(ValidationError) as exc:
        validate_request({"scene": {"bounces": bounces}})
    (line,) = error_lines(exc.value)
    assert line.startswith("scene.bounces:"), line


def test_negative_sky_light() -> None:
    with pytest.raises(ValidationError) as exc:
        validate_request({"scene": {"sky_light": -0.5}})
    (line,) = error_lines(exc.value)
    assert line.startswith("scene.sky_light:"), line
