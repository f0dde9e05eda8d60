"""Issue 10, shadows: the request fields, their limit, the cache key, and one shadow atlas
per probe whatever its faces, mip levels and sample count."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from renderer.cache_key import cache_key
from renderer.limits import RenderLimits
from renderer.pipeline import render_request
from renderer.render import shadows
from renderer.render.face_render import get_renderer
from renderer.validate import error_lines, validate_request

LIGHTS = [
    {"type": "directional"},
    {"type": "point", "position": [0, 3, 0]},
    {"type": "spot", "position": [0, 3, 0]},
]
OBJECTS = [
    {"type": "sphere", "center": [0, 1, -3]},
    {"type": "plane"},
]


def test_every_light_casts_by_default() -> None:
    req = validate_request({"scene": {"lights": LIGHTS}})
    assert [light.shadows for light in req.scene.lights] == [True, True, True]
    assert req.scene.shadow_map_size == 1024


def test_shadow_map_size_is_bounded_by_the_setting() -> None:
    body = {"scene": {"shadow_map_size": 2048}}
    validate_request(body)  # the default bound is 4096
    with pytest.raises(ValidationError) as exc:
        validate_request(body, RenderLimits(max_shadow_map_size=1024))
    assert error_lines(exc.value) == ["scene.shadow_map_size: must be at most 1024"]
    with pytest.raises(ValidationError) as exc:
        validate_request({"scene": {"shadow_map_size": 8}})
    assert error_lines(exc.value)[0].startswith("scene.shadow_map_size:")


def test_shadows_change_the_cache_key() -> None:
    on = validate_request({"scene": {"lights": [LIGHTS[0]]}})
    off = validate_request({"scene": {"lights": [{**LIGHTS[0], "shadows": False}]}})
    assert cache_key(on) != cache_key(off)


@pytest.mark.parametrize("samples", [1, 4])
def test_one_atlas_per_probe(monkeypatch: pytest.MonkeyPatch, samples: int) -> None:
    made: list[shadows.ShadowPlan] = []
    real = shadows.ShadowAtlas.__init__

    def counting(self: shadows.ShadowAtlas, ctx, p, draws, target) -> None:  # type: ignore[no-untyped-def]
        made.append(p)
        real(self, ctx, p, draws, target)

    monkeypatch.setattr(shadows.ShadowAtlas, "__init__", counting)
    get_renderer().shadow_maps.clear()  # a kept atlas of this scene would be reused
    body = {
        "size": 32,
        "format": "ktx2",
        "mipmaps": True,
        "samples": samples,
        # bounces 0: a bounce probe is a probe of its own, with its own atlas
        "scene": {"lights": LIGHTS, "objects": OBJECTS, "bounces": 0},
    }
    render_request(validate_request(body))
    assert len(made) == 1
    assert len(made[0].tiles) == 1 + 6 + 1  # directional, point (a cube), spot
    body["scene"]["lights"] = [{**x, "shadows": False} for x in LIGHTS]
    render_request(validate_request(body))
    assert len(made) == 1  # nothing casts: no atlas at all
