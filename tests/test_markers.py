"""Issue 2, check 2: a marker sphere on each axis shows up at the centre of its own face,
in every output (each read back by an independent reader)."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.readers import FACE_OUTPUTS, levels_from_output, png_pixels
from tests.scenes import AXES, MARKER_COLOURS, markers_scene

OUTPUTS = FACE_OUTPUTS + [{"format": "ktx2", "pixel": "rgba16f", "mipmaps": True}]


@pytest.mark.parametrize("seam", ["fov", "none"])
@pytest.mark.parametrize("size", [15, 64])
@pytest.mark.parametrize("output", OUTPUTS, ids=lambda o: "-".join(map(str, o.values())))
def test_centre_texel_shows_its_marker(size: int, seam: str, output: dict) -> None:
    position = (0.5, 1.0, -2.0)  # off the origin, so the camera really moves
    req = validate_request(
        {
            "size": size,
            "seam": seam,
            "position": list(position),
            "scene": markers_scene(position),
            **output,
        }
    )
    levels = levels_from_output(req.format, req.layout, render_request(req).data)
    for level in levels:
        n = level.shape[1]
        if n < 8:  # below that a texel's footprint reaches past the marker
            continue
        for face, colour in enumerate(MARKER_COLOURS):
            # even sizes have no centre texel: all four around the centre must match
            rows = {(n - 1) // 2, n // 2}
            for r in rows:
                for c in rows:
                    got = level[face, r, c, :3].astype(np.float64)
                    if level.dtype == np.uint8:
                        got = got / 255.0
                    np.testing.assert_allclose(
                        got, colour, atol=1e-3, err_msg=f"face {face} level {n}"
                    )


@pytest.mark.parametrize("size", [64, 100])
def test_equirect_axes(size: int) -> None:
    req = validate_request({"size": size, "layout": "equirect", "scene": markers_scene()})
    img = png_pixels(render_request(req).data)
    h, w = img.shape[:2]
    # longitude 0 looks toward -Z (centre), +X at 3/4 width, -X at 1/4, +Z at the seam.
    spots = {
        5: (h // 2, w // 2),
        0: (h // 2, 3 * w // 4),
        1: (h // 2, w // 4),
        4: (h // 2, 0),
        2: (0, w // 2),
        3: (h - 1, w // 2),
    }
    for face, (r, c) in spots.items():
        # each channel saturated (>= 250) or dark (<= 5), never in between
        got = img[r, c, :3].astype(int)
        assert ((got >= 250) | (got <= 5)).all(), (face, got)
        assert tuple(int(v >= 250) for v in got) == MARKER_COLOURS[face], (face, AXES[face])
