"""Babylon.js (the real @babylonjs/core package) in Chromium: its texture loader does not take
cubeprobe's KTX2 cube as a cube map, and takes the DDS one (rgba8 and rgba16f, with mips) as
a left-handed cube: Babylon's skybox along its direction (x, y, z) shows the probe's
(-x, y, z), where Babylon's glTF loader (a root node negating X) puts that part of the scene."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.analytic import srgb8

from .engine_pages import engine_page

AXES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
DIAGONALS = [(1, 1, 1), (-1, 1, 1), (1, -1, 1), (1, 1, -1)]
SKY = {"background": {"type": "direction"}}


@pytest.fixture(scope="module")
def babylon(browser: Any) -> Iterator[Any]:
    files = {}
    for name, fields in {
        "sky-rgba8.ktx2": {"format": "ktx2", "mipmaps": True},
        "sky-rgba8.dds": {"format": "dds", "mipmaps": True},
        "sky-rgba16f.dds": {"format": "dds", "pixel": "rgba16f", "mipmaps": True},
    }.items():
        files[name] = render_request(validate_request({"size": 64, "scene": SKY, **fields})).data
    with engine_page(browser, files, "babylon.html") as page:
        yield page


def test_babylon_does_not_take_the_ktx2_cube(babylon: Any) -> None:
    out = babylon.evaluate("(a) => babylon.skybox(a)", {"url": "/files/sky-rgba8.ktx2", "dirs": []})
    print("Babylon.js", babylon.evaluate("babylon.version"), "on KTX2:", out["error"])
    assert out["error"] is not None and not out["ready"]


@pytest.mark.parametrize("name", ["sky-rgba8.dds", "sky-rgba16f.dds"])
def test_babylon_takes_the_dds_cube_left_handed(babylon: Any, name: str) -> None:
    dirs = [list(map(float, d)) for d in AXES + DIAGONALS]
    out = babylon.evaluate("(a) => babylon.skybox(a)", {"url": f"/files/{name}", "dirs": dirs})
    assert out["error"] is None and out["isCube"] and out["ready"]
    assert out["dds"]["isCube"] and out["dds"]["mipmapCount"] == 7 and out["dds"]["width"] == 64
    for d, colour in zip(dirs, out["colours"], strict=True):
        v = np.asarray(d) / np.linalg.norm(d)
        linear = 0.5 * (v * [-1, 1, 1]) + 0.5
        # StandardMaterial works in gamma space: the sRGB bytes of rgba8 are shown as they
        # are, and so are the linear values of rgba16f (no image processing here).
        want = srgb8(linear) if "rgba8" in name else np.floor(linear * 255 + 0.5)
        assert np.abs(np.asarray(colour) - want).max() <= 3, (name, d, colour, want)
