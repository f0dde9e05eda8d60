"""Issue 11 in Chromium with the real `three` package: a `filter: "ggx"` KTX2 chain asked of
the running service, loaded through three's KTX2Loader and app/static/cubeprobe-three.js,
shows the direction sky on a mirror sphere (MeshStandardMaterial, metalness 1, roughness 0,
scene.environment), and each sampled level shows the prefiltered sky at that roughness.

References are analytic, computed here: the reflection vector R of every pixel by ray
tracing the camera (test_three.py), the sky 0.5 + 0.5 d there, and on the rough levels
0.5 + 0.5 k(alpha) R with k by quadrature (tests/ibl/quadrature.py), alpha = roughness^2.
A face swapped or mirrored in any level moves those colours by tens of steps.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest

from tests.analytic import srgb8
from tests.ibl.quadrature import k_linear

from .engine_pages import engine_page
from .test_three import (
    AXES,
    DIAGONALS,
    SKY,
    SPHERE_SEGMENTS,
    interior,
    pixels,
    sphere_hits,
    where_seen,
)

CANVAS = 256
SIZE = 64  # 7 levels: level L holds roughness L / 6
VIEW = {"fov": 45.0, "position": [math.sqrt(3)] * 3, "target": [0.0, 0.0, 0.0]}
# 16x16, 8x8 and the 1x1 level (roughness 1: one value, the sky's mean, on every face).
# Bilinear lookups between texel centres of a linear sky are exact to < 0.002 at 8x8.
LEVELS = [2, 3, 6]


@pytest.fixture(scope="module")
def chains(server: Any) -> dict[str, bytes]:
    """The ggx KTX2 of the direction sky, from the service, per pixel format."""
    out = {}
    for pixel in ("rgba8", "rgba16f"):
        body = {"size": SIZE, "format": "ktx2", "filter": "ggx", "pixel": pixel, "scene": SKY}
        made = httpx.post(server.url + "/cubemap", json=body, timeout=120,
                          headers={"Accept": "application/json"})  # fmt: skip
        assert made.status_code == 201, made.text
        got = httpx.get(server.url + made.json()["url"], timeout=30)
        assert got.status_code == 200
        out[f"ggx-{pixel}.ktx2"] = got.content
    return out


@pytest.fixture(scope="module")
def page(browser: Any, chains: dict[str, bytes]) -> Iterator[Any]:
    with engine_page(browser, chains, "index.html") as p:
        yield p


def sample_pixels(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`count` pixels spread over the sphere's inside (rows, cols) and their reflection."""
    hit, n, rays = sphere_hits(VIEW, CANVAS)
    refl = rays - 2 * np.sum(rays * n, axis=-1, keepdims=True) * n
    rows, cols = np.nonzero(interior(hit, 3))
    pick = np.linspace(0, len(rows) - 1, count).astype(int)
    return rows[pick], cols[pick], refl[rows[pick], cols[pick]]


@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
def test_ggx_chain_on_a_mirror_sphere_and_at_each_roughness(page: Any, pixel: str) -> None:
    out = page.evaluate(
        "(a) => harness.ggxScene(a)",
        {"url": f"/files/ggx-{pixel}.ktx2", "size": CANVAS, "view": VIEW,
         "sphere": SPHERE_SEGMENTS, "levels": LEVELS},
    )  # fmt: skip
    info = out["info"]
    assert info["levels"] == 7 and info["mipmaps"] == 6 and info["seam"] == "fov"
    assert info["pixel"] == pixel

    # Roughness 0: the scene itself on the mirror, toward every axis and four diagonals.
    mirror = pixels(out["mirror"], CANVAS)
    worst = 0
    for d in AXES + DIAGONALS:
        row, col, refl = where_seen(VIEW, CANVAS, d)
        err = int(np.abs(mirror[row, col, :3].astype(int) - srgb8(0.5 * refl + 0.5)).max())
        worst = max(worst, err)
        # 4 steps: PMREM's resampling at the dark end of sRGB (as in test_three.py).
        assert err <= 4, f"mirror toward {d}: {mirror[row, col, :3]}"

    # Each level L: roughness L/6, the linear sky prefilters to 0.5 + 0.5 k(alpha) R. 4 steps:
    # the prefilter is within 0.003 of quadrature, 2 steps at the dark end; sRGB8 storage.
    rows, cols, refl = sample_pixels(200)
    errors = []
    for level, text in zip(LEVELS, out["rough"], strict=True):
        alpha = (level / 6) ** 2
        want = srgb8(0.5 + 0.5 * k_linear(alpha) * refl)
        if SIZE >> level == 1:  # one texel, the mean of the six faces: the sky's mean
            want = np.broadcast_to(srgb8(np.full(3, 0.5)), want.shape)
        got = pixels(text, CANVAS)[rows, cols, :3].astype(int)
        err = int(np.abs(got - want).max())
        errors.append(err)
        assert err <= 4, f"level {level} (roughness {level / 6:.3f}): {err} steps"
    print(f"ggx {pixel}: mirror worst {worst} steps; levels {LEVELS}: worst {errors} steps")
