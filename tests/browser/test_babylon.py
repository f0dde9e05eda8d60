"""Babylon.js (the real @babylonjs/core package) in Chromium: its texture loader does not take
cubeprobe's KTX2 cube as a cube map, and takes the DDS one (rgba8 and rgba16f, with mips) as
a left-handed cube: Babylon's skybox along its direction (x, y, z) shows the probe's
(-x, y, z), where Babylon's glTF loader (a root node negating X) puts that part of the scene.

app/static/cubeprobe-babylon.js loads the KTX2 cube (and the DDS one) as a Babylon cube
texture with every level, in that same orientation: a mirror sphere shows each direction,
its texels read back per level are the KTX2 file's (read by ktx-parse), mirrored, and equal
those Babylon's own DDS path uploads. Where each direction appears on the sphere is computed
here by ray tracing Babylon's left-handed camera."""

from __future__ import annotations

import base64
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.analytic import srgb8

from .engine_pages import ROOT, engine_page

AXES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
DIAGONALS = [(1, 1, 1), (-1, 1, 1), (1, -1, 1), (1, 1, -1)]
SKY = {"background": {"type": "direction"}}
CANVAS = 256
# Seen from (1, 1, 1) * 3, every axis and these diagonals reflect well inside the outline.
VIEW = {"fov": 45.0, "position": [math.sqrt(3)] * 3, "target": [0.0, 0.0, 0.0]}
SEGMENTS = 128
HALF_FLOAT, UNSIGNED_BYTE = 2, 0  # Babylon's Constants.TEXTURETYPE_*


@pytest.fixture(scope="module")
def files() -> dict[str, bytes]:
    out = {}
    for name, fields in {
        "sky-rgba8.ktx2": {"format": "ktx2", "mipmaps": True},
        "sky-rgba16f.ktx2": {"format": "ktx2", "pixel": "rgba16f", "mipmaps": True},
        "sky-zstd.ktx2": {"format": "ktx2", "mipmaps": True, "supercompression": "zstd"},
        "sky-rgba8.dds": {"format": "dds", "mipmaps": True},
        "sky-rgba16f.dds": {"format": "dds", "pixel": "rgba16f", "mipmaps": True},
        "npot-48.ktx2": {"format": "ktx2", "size": 48},
    }.items():
        out[name] = render_request(validate_request({"size": 64, "scene": SKY, **fields})).data
    return out


@pytest.fixture(scope="module")
def babylon(browser: Any, files: dict[str, bytes]) -> Iterator[Any]:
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


def unit(v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def reflections(view: dict[str, Any], size: int) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel (rows top first) of Babylon's FreeCamera at view.position looking at
    view.target (vertical fov, +Y up, left-handed: right = up x forward): whether the ray
    hits the unit sphere with a margin of 3 pixels, and the reflected ray there."""
    eye = np.asarray(view["position"], dtype=np.float64)
    forward = unit(np.asarray(view["target"]) - eye)
    right = unit(np.cross([0.0, 1.0, 0.0], forward))
    up = np.cross(forward, right)
    t = math.tan(math.radians(view["fov"]) / 2)
    c = (np.arange(size) + 0.5) / size * 2 - 1
    rays = unit(forward + t * (c[None, :, None] * right + -c[:, None, None] * up))
    b = rays @ eye
    disc = b * b - (eye @ eye - 1.0)
    hit = disc > 0
    normals = unit(eye + (-b - np.sqrt(np.where(hit, disc, 0.0)))[..., None] * rays)
    inside = hit.copy()
    for dy in range(-3, 4):
        for dx in range(-3, 4):
            inside &= np.roll(np.roll(hit, dy, axis=0), dx, axis=1)
    return inside, rays - 2 * np.sum(rays * normals, axis=-1, keepdims=True) * normals


def canvas(text: str) -> np.ndarray:
    """engine.readPixels' RGBA, rows bottom first, as rows top first."""
    return np.frombuffer(base64.b64decode(text), np.uint8).reshape(CANVAS, CANVAS, 4)[::-1]


def shown(refl: np.ndarray, pixel: str) -> np.ndarray:
    """What the mirror shows along Babylon's direction refl: the sky of the probe's
    (-x, y, z). StandardMaterial shows rgba8's sRGB bytes as they are (gammaSpace) and
    encodes rgba16f's linear values with Babylon's toGammaSpace, x^(1/2.2)."""
    linear = 0.5 * (np.asarray(refl) * [-1, 1, 1]) + 0.5
    if pixel == "rgba8":
        return srgb8(linear)
    return np.floor(np.clip(linear, 0, 1) ** (1 / 2.2) * 255 + 0.5)


def mirror(babylon: Any, name: str, via: str, texels: bool = False, pbr: bool = False) -> Any:
    return babylon.evaluate(
        "(a) => babylon.mirrorSphere(a)",
        {"url": f"/files/{name}", "via": via, "size": CANVAS, "view": VIEW,
         "segments": SEGMENTS, "texels": texels, "pbr": pbr},
    )  # fmt: skip


def texel_levels(levels: list[list[dict[str, str]]], pixel: str) -> list[np.ndarray]:
    """Babylon's readPixels of every (level, face) as (6, n, n, 4) float64."""
    out = []
    for faces in levels:
        arrays = []
        for face in faces:
            raw = base64.b64decode(face["data"])
            kind = {"Uint8Array": np.uint8, "Float32Array": np.float32, "Uint16Array": np.float16}
            arrays.append(np.frombuffer(raw, kind[face["kind"]]).astype(np.float64))
        n = math.isqrt(arrays[0].size // 4)
        out.append(np.stack(arrays).reshape(6, n, n, 4))
    return out


def test_module_writes_the_services_dds(babylon: Any, files: dict[str, bytes]) -> None:
    """ktx2ToDds (the mirroring the module hands Babylon) gives, byte for byte, the DDS file
    the service renders for the same request."""
    for pixel in ("rgba8", "rgba16f"):
        out = babylon.evaluate("(a) => babylon.toDds(a)", {"url": f"/files/sky-{pixel}.ktx2"})
        assert base64.b64decode(out) == files[f"sky-{pixel}.dds"], pixel
    zstd = babylon.evaluate("(a) => babylon.toDds(a)", {"url": "/files/sky-zstd.ktx2"})
    assert base64.b64decode(zstd) == files["sky-rgba8.dds"]


@pytest.mark.parametrize(
    "name", ["sky-rgba8.ktx2", "sky-rgba16f.ktx2", "sky-zstd.ktx2", "sky-rgba16f.dds"]
)
def test_module_cube_on_a_mirror_sphere(babylon: Any, files: dict[str, bytes], name: str) -> None:
    from tests.readers import levels_from_ktx2

    pixel = "rgba16f" if "rgba16f" in name else "rgba8"
    out = mirror(babylon, name, "module", texels=True)
    info = out["info"]
    assert info["isCube"] and info["className"] == "CubeTexture" and info["width"] == 64
    assert info["coordinatesMode"] == info["CUBIC_MODE"]
    assert info["type"] == (HALF_FLOAT if pixel == "rgba16f" else UNSIGNED_BYTE)
    assert info["gammaSpace"] is (pixel == "rgba8")
    meta = info["cubeprobe"]
    assert meta["pixel"] == pixel and meta["levels"] == 7 and meta["size"] == 64
    assert meta["loader"] == ("dds" if name.endswith(".dds") else "ktx-parse")
    # Every level as Babylon holds it: the KTX2 file's faces, +X and -X swapped and each
    # mirrored left to right (the left-handed cube). RGB only for rgba8: Babylon's DDS
    # reader (9.37.1) takes the alpha of A8R8G8B8 from the blue byte (its mask-to-byte
    # function maps 0xff000000 to byte 0), for its own DDS path as for this one.
    channels = 3 if pixel == "rgba8" else 4
    got = texel_levels(out["levels"], pixel)
    ktx2 = levels_from_ktx2(files[f"sky-{pixel}.ktx2"])
    assert len(got) == len(ktx2) == 7
    for level, (mine, theirs) in enumerate(zip(got, ktx2, strict=True)):
        want = theirs[[1, 0, 2, 3, 4, 5], :, ::-1, :channels].astype(np.float64)
        assert np.abs(mine[..., :channels] - want).max() <= 1e-3, (name, level)
    worst = check_mirror(canvas(out["pixels"]), name, pixel)
    print(f"{name}: Babylon mirror sphere, worst of 10 directions: {worst} steps")


def check_mirror(img: np.ndarray, name: str, pixel: str) -> int:
    """The worst error, in steps, at the pixels that reflect the axes and diagonals."""
    inside, refl = reflections(VIEW, CANVAS)
    worst = 0
    for d in AXES + DIAGONALS:
        score = np.where(inside, refl @ unit(d), -2.0)
        row, col = np.unravel_index(int(np.argmax(score)), score.shape)
        assert score[row, col] > math.cos(math.radians(2)), f"{d} is not seen on the sphere"
        want = shown(refl[row, col], pixel)
        got_px = img[row, col, :3].astype(int)
        err = int(np.abs(got_px - want).max())
        worst = max(worst, err)
        # 4 steps, or 0.002 linear at the dark end, where x^(1/2.2) makes 0.0014 (filtering
        # across the -Y face's darkest texels) 12 steps.
        dark = np.abs((got_px / 255) ** 2.2 - (want / 255) ** 2.2).max() <= 0.002
        assert err <= 4 or (pixel == "rgba16f" and dark), (name, d, got_px, want)
    return worst


@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
def test_module_cube_as_the_pbr_environment(babylon: Any, pixel: str) -> None:
    """scene.environmentTexture for a PBRMaterial mirror (metallic 1, roughness 0): PBR
    decodes rgba8 (gammaSpace) to linear and takes rgba16f as linear, and encodes its output
    with x^(1/2.2): the same picture as StandardMaterial's."""
    out = mirror(babylon, f"sky-{pixel}.ktx2", "module", pbr=True)
    worst = check_mirror(canvas(out["pixels"]), f"pbr {pixel}", pixel)
    print(f"sky-{pixel}.ktx2: Babylon PBR environment, worst of 10 directions: {worst} steps")


@pytest.mark.parametrize("pixel", ["rgba8", "rgba16f"])
def test_module_ktx2_is_oriented_like_babylons_own_dds(babylon: Any, pixel: str) -> None:
    """The module's KTX2 cube and Babylon's own DDS path hold the same texels at every
    level; for rgba8 (both gammaSpace) the mirror spheres are the same picture."""
    mine = mirror(babylon, f"sky-{pixel}.ktx2", "module", texels=True)
    theirs = mirror(babylon, f"sky-{pixel}.dds", "babylon", texels=True)
    for a, b in zip(texel_levels(mine["levels"], pixel), texel_levels(theirs["levels"], pixel),
                    strict=True):  # fmt: skip
        assert np.array_equal(a, b)
    if pixel == "rgba8":
        inside, _ = reflections(VIEW, CANVAS)
        diff = np.abs(canvas(mine["pixels"]).astype(int) - canvas(theirs["pixels"]))[inside]
        assert diff.max() <= 1


def test_module_is_served(server: Any) -> None:
    import httpx

    r = httpx.get(server.url + "/static/cubeprobe-babylon.js", timeout=10)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/javascript")
    assert r.content == (ROOT / "app" / "static" / "cubeprobe-babylon.js").read_bytes()
    # No static imports: the caller's BABYLON, and ktx-parse / fzstd only on demand.
    assert not [line for line in r.text.splitlines() if line.startswith("import ")]


def test_module_refuses_sizes_babylons_dds_loader_cannot_take(babylon: Any) -> None:
    """A 48-texel cube (no mips) through Babylon's DDS loader reads back black (9.37.1): the
    module says so instead of handing back an empty texture."""
    with pytest.raises(Exception, match="power-of-two size"):
        babylon.evaluate(
            "(a) => babylon.mirrorSphere(a)",
            {"url": "/files/npot-48.ktx2", "via": "module", "size": 16, "view": VIEW,
             "segments": 8, "texels": False},
        )  # fmt: skip


def test_module_works_from_a_copy(babylon: Any) -> None:
    out = babylon.evaluate("(a) => babylon.fromACopy(a)", {"url": "/files/sky-zstd.ktx2"})
    assert out["isCube"] and out["ready"] and out["info"]["levels"] == 7
    assert out["missing"] is not None  # without them, nothing next to the copy to import
