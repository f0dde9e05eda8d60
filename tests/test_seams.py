"""Issue 2, check 3: adjacent faces hold identical edge texels with seam "fov" (every mip level,
every sample count) and visibly different ones with seam "none"."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.analytic import shared_texels
from tests.readers import levels_from_output
from tests.scenes import edge_scene


def edge_steps(level: np.ndarray) -> float:
    """Mean absolute difference, in 8-bit steps, between texels adjacent faces share."""
    diffs = []
    scale = 1.0 if level.dtype == np.uint8 else 255.0
    for group in shared_texels(level.shape[1]):
        values = [level[t][:3].astype(np.float64) * scale for t in group]
        for a in range(len(values)):
            for b in range(a + 1, len(values)):
                diffs.append(np.abs(values[a] - values[b]).mean())
    return float(np.mean(diffs))


@pytest.mark.parametrize("samples", [1, 4, 8])
@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
def test_fov_edges_are_shared_at_every_level(samples: int, pixel: str) -> None:
    req = validate_request(
        {
            "size": 64,
            "seam": "fov",
            "format": "ktx2",
            "pixel": pixel,
            "mipmaps": True,
            "samples": samples,
            "scene": edge_scene(),
        }
    )
    levels = levels_from_output("ktx2", "", render_request(req).data)
    assert len(levels) == 7
    for level in levels:
        if level.shape[1] == 1:
            # a 1x1 face is all edge: a seam-free 1x1 level holds the mean on every face
            assert (level == level[0]).all()
            continue
        assert edge_steps(level) <= 0.05, level.shape


@pytest.mark.parametrize("samples", [1, 4, 8])
@pytest.mark.parametrize("layout", ["cross-horizontal", "faces"])
def test_fov_edges_in_png(samples: int, layout: str) -> None:
    req = validate_request(
        {"size": 63, "samples": samples, "layout": layout, "scene": edge_scene(3)}
    )
    (level,) = levels_from_output("png", layout, render_request(req).data)
    assert edge_steps(level) <= 0.05


def test_none_shows_seams() -> None:
    req = validate_request({"size": 64, "seam": "none", "scene": edge_scene()})
    (level,) = levels_from_output("png", "cross-horizontal", render_request(req).data)
    assert edge_steps(level) > 1.0


def test_edges_agree_before_the_fix() -> None:
    """Rendering alone (no anti-aliasing, level 0) already puts the same scene on both sides."""
    from renderer.render import face_render
    from renderer.render.face_render import get_renderer

    req = validate_request({"size": 64, "scene": edge_scene()})
    original = face_render.average_edges
    face_render.average_edges = lambda level: level  # type: ignore[assignment]
    try:
        (level,) = get_renderer().render(req)
    finally:
        face_render.average_edges = original
    assert edge_steps(level) <= 0.05
