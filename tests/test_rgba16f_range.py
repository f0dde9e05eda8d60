"""rgba16f stores linear values (README "The request", "Outputs"): radiance above 1 comes
back as it was rendered, not clamped to the 0..1 of an 8-bit texel. A sky of (7.5, 1000,
0.25) and an emissive sphere of (3, 0, 12) in front of it, no lights: every level of the
face away from the sphere reads the sky (the 1-texel level, whose footprint reaches round
to the sphere, must still exceed 1), and the sphere's middle its emissive colour, in a
KTX2 read by ktx-parse (Node) and a DDS read by tests/test_dds.py's parser."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.lighting.geometry import hit_sphere, texel_directions
from tests.readers import levels_from_ktx2
from tests.test_dds import levels_of, parse_dds

SKY = np.array([7.5, 1000.0, 0.25])  # exact in half floats
EMISSIVE = np.array([3.0, 0.0, 12.0])
CENTRE, RADIUS, N = np.array([0.0, 0.0, -3.0]), 1.0, 32


def levels(fmt: str) -> list[np.ndarray]:
    req = {
        "size": N,
        "format": fmt,
        "pixel": "rgba16f",
        "mipmaps": True,
        "scene": {
            "background": {"type": "color", "color": SKY.tolist()},
            "ambient": [0, 0, 0],
            "sky_light": 0.0,
            "objects": [
                {
                    "type": "sphere",
                    "center": CENTRE.tolist(),
                    "radius": RADIUS,
                    "material": {"color": [0, 0, 0], "emissive": EMISSIVE.tolist()},
                },
            ],  # fmt: skip
        },
    }
    data = render_request(validate_request(req)).data
    if fmt == "ktx2":
        return levels_from_ktx2(data)
    return levels_of(parse_dds(data))


@pytest.mark.parametrize("fmt", ["ktx2", "dds"])
def test_rgba16f_keeps_values_above_one(fmt: str) -> None:
    chain = levels(fmt)
    assert len(chain) == 6 and all(level.dtype == np.float16 for level in chain)
    assert chain[-1][4, 0, 0, 0] > 7.0 and chain[-1][4, 0, 0, 1] > 900.0
    for i, level in enumerate(chain[:-1]):  # +Z looks away from the sphere: sky only
        rgb = level[4, ..., :3].astype(np.float64)
        assert np.allclose(rgb, SKY, rtol=1e-3), (i, rgb.min(axis=(0, 1)), rgb.max(axis=(0, 1)))
    d = texel_directions(N)
    middle = np.isfinite(hit_sphere(np.zeros(3), d, CENTRE, 0.8 * RADIUS))
    assert middle.sum() > 50
    seen = chain[0][..., :3].astype(np.float64)[middle]
    assert np.allclose(seen, EMISSIVE, rtol=1e-3, atol=1e-3), (seen.min(axis=0), seen.max(axis=0))
