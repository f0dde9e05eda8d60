"""Issue 15 in Chromium with the real `three` npm package: three's own DDSLoader reads the
rgba8 DDS cube with its mips; app/static/cubeprobe-three.js loads KTX2 and DDS probes as cube
textures that show the right directions on a mirror sphere and as the background, corrects
the seam lookup, and turns SH JSON into a LightProbe that matches getIrradianceAt.

Pages are served from disk (engine_pages.py). Where each direction appears on the sphere is
computed here by ray tracing the same camera.
"""

from __future__ import annotations

import base64
import json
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
# Seen from (1, 1, 1) * 3, every axis and these diagonals reflect well inside the sphere's
# outline (only directions near -(1, 1, 1) hide behind it).
VIEW = {"fov": 45.0, "position": [math.sqrt(3)] * 3, "target": [0.0, 0.0, 0.0]}
SPHERE_SEGMENTS = [256, 128]


def unit(v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def pixel_rays(view: dict[str, Any], size: int) -> tuple[np.ndarray, np.ndarray]:
    """Camera position and the (size, size, 3) ray through each pixel centre, rows top first,
    for three's PerspectiveCamera(fov, 1).lookAt(target) with +Y up."""
    eye = np.asarray(view["position"], dtype=np.float64)
    forward = unit(np.asarray(view["target"]) - eye)
    right = unit(np.cross(forward, [0.0, 1.0, 0.0]))
    up = np.cross(right, forward)
    t = math.tan(math.radians(view["fov"]) / 2)
    c = (np.arange(size) + 0.5) / size * 2 - 1
    x, y = c[None, :], -c[:, None]
    rays = forward + t * x[..., None] * right + t * y[..., None] * up
    return eye, unit(rays)


def sphere_hits(view: dict[str, Any], size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pixel: hit mask on the unit sphere, the normal there, the view ray."""
    eye, rays = pixel_rays(view, size)
    b = rays @ eye
    disc = b * b - (eye @ eye - 1.0)
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0.0))
    normals = unit(eye + t[..., None] * rays)
    return hit, normals, rays


def interior(hit: np.ndarray, margin: int) -> np.ndarray:
    """Pixels whose whole (2*margin+1)^2 neighbourhood is on the sphere."""
    out = hit.copy()
    for dy in range(-margin, margin + 1):
        for dx in range(-margin, margin + 1):
            out &= np.roll(np.roll(hit, dy, axis=0), dx, axis=1)
    return out


def where_seen(view: dict[str, Any], size: int, d: Any) -> tuple[int, int, np.ndarray]:
    """The pixel of the mirror sphere whose reflected ray is closest to d, and that ray."""
    hit, n, rays = sphere_hits(view, size)
    refl = rays - 2 * np.sum(rays * n, axis=-1, keepdims=True) * n
    score = np.where(interior(hit, 3), refl @ unit(d), -2.0)
    row, col = np.unravel_index(int(np.argmax(score)), score.shape)
    assert score[row, col] > math.cos(math.radians(2)), f"{d} is not seen on the sphere"
    return int(row), int(col), refl[row, col]


def pixels(text: str, size: int) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype=np.uint8).reshape(size, size, 4)


@pytest.fixture(scope="module")
def files() -> dict[str, bytes]:
    """Probes rendered once for the module: path under /files/ -> bytes."""
    out: dict[str, bytes] = {}
    for name, fields in {
        "sky-rgba8.ktx2": {"format": "ktx2", "mipmaps": True},
        "sky-rgba16f.ktx2": {"format": "ktx2", "pixel": "rgba16f", "mipmaps": True},
        "sky-zstd.ktx2": {"format": "ktx2", "mipmaps": True, "supercompression": "zstd"},
        "sky-rgba8.dds": {"format": "dds", "mipmaps": True},
        "sky-rgba16f.dds": {"format": "dds", "pixel": "rgba16f", "mipmaps": True},
        "small-fov.ktx2": {"format": "ktx2", "size": 4},
    }.items():
        req = validate_request({"size": 64, "scene": SKY, **fields})
        out[name] = render_request(req).data
    return out


@pytest.fixture(scope="module")
def harness(browser: Any, files: dict[str, bytes]) -> Iterator[Any]:
    with engine_page(browser, files, "index.html") as page:
        assert page.evaluate("harness.revision") == "187"
        yield page


def test_three_ddsloader_reads_the_rgba8_cube_with_its_mips(
    harness: Any, files: dict[str, bytes]
) -> None:
    """three's DDSLoader: six faces with all 7 levels. As three.js samples cubes, each axis
    shows the direction sky's colour there; a raw GL lookup shows the file's own faces."""
    out = harness.evaluate(
        "(a) => harness.ddsAxes(a)", {"url": "/files/sky-rgba8.dds", "dirs": AXES}
    )
    info = out["info"]
    assert info["faces"] == 6 and info["levels"] == 7 and info["width"] == 64
    assert info["format"] == info["RGBAFormat"]
    axes = np.asarray(AXES, dtype=float)
    for d, colour in zip(AXES, out["background"], strict=True):
        assert np.abs(np.asarray(colour) - srgb8(0.5 * np.asarray(d) + 0.5)).max() <= 2, d
    got = np.frombuffer(base64.b64decode(out["pixels"]), np.uint8).reshape(7, 6, 4)[..., :3]
    # Raw lookups (OpenGL's table, no three.js flip) see the left-handed file: along +X the
    # sky of cubeprobe's -X.
    mirrored = axes * [-1, 1, 1]
    assert np.abs(got[0].astype(int) - srgb8(0.5 * mirrored + 0.5)).max() <= 1
    # Every level: the mean of the 2x2 centre texels (the texel itself at 1x1) of the face
    # that looks that way in the KTX2 file of the same request (read with ktx-parse); the
    # +X slot holds the -X face and vice versa.
    from tests.readers import levels_from_ktx2

    for level, texels in enumerate(levels_from_ktx2(files["sky-rgba8.ktx2"])):
        n = texels.shape[1]
        lo, hi = max(0, n // 2 - 1), n // 2 + 1
        want = texels[[1, 0, 2, 3, 4, 5], lo:hi, lo:hi, :3].astype(float).mean(axis=(1, 2))
        assert np.abs(got[level] - want).max() <= 1.0, level


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "cube_loader"),
    [("sky-rgba8.ktx2", False), ("sky-rgba16f.ktx2", False), ("sky-zstd.ktx2", False),
     ("sky-rgba8.dds", False), ("sky-rgba16f.dds", False), ("sky-rgba16f.ktx2", True)],
)  # fmt: skip
def test_mirror_sphere_and_background_show_each_direction(
    harness: Any, name: str, cube_loader: bool
) -> None:
    """cube_loader: a KTX2Loader that gives cube textures is used (three 0.187's gives 2D)."""
    dirs = [list(map(float, d)) for d in AXES + DIAGONALS]
    out = harness.evaluate(
        "(a) => harness.mirrorScene(a)",
        {"url": f"/files/{name}", "size": CANVAS, "view": VIEW, "dirs": dirs,
         "sphere": SPHERE_SEGMENTS, "cubeLoader": cube_loader,
         "seam": "fov" if name.endswith(".dds") else None},
    )  # fmt: skip
    info = out["info"]
    rgba16f = "rgba16f" in name
    assert info["isCubeTexture"] and info["instanceOfCubeTexture"]
    assert info["levels"] == 7 and info["mipmaps"] == 6 and info["size"] == 64
    assert info["type"] == info["expected"]["HalfFloatType" if rgba16f else "UnsignedByteType"]
    space = "LinearSRGBColorSpace" if rgba16f else "SRGBColorSpace"
    assert info["colorSpace"] == info["expected"][space]
    assert info["mapping"] == info["expected"]["CubeReflectionMapping"]
    via = "KTX2Loader" if cube_loader else "ktx-parse"
    assert info["loader"] == ("dds" if name.endswith(".dds") else via)
    # KTX2 records its seam mode; for a DDS the test passes it, as a user would.
    assert info["seam"] == "fov" and info["lookupScales"][0] == 63 / 64
    img = pixels(out["mirror"], CANVAS)
    worst = 0
    for d in dirs:
        row, col, refl = where_seen(VIEW, CANVAS, d)
        err = np.abs(img[row, col, :3].astype(int) - srgb8(0.5 * refl + 0.5)).max()
        worst = max(worst, int(err))
        # 4 steps: the dark end of sRGB, where 0.0012 linear (PMREM's resampling) is 4 steps.
        assert err <= 4, (
            f"{name}: mirror toward {d}: {img[row, col, :3]} vs {srgb8(0.5 * refl + 0.5)}"
        )
    print(f"{name}: mirror sphere, worst of 10 directions: {worst} steps")
    for d, colour in zip(dirs, out["background"], strict=True):
        want = srgb8(0.5 * unit(d) + 0.5)
        assert np.abs(np.asarray(colour) - want).max() <= 2, f"{name}: background toward {d}"


def test_lookup_correction_hits_texel_centres(harness: Any) -> None:
    """A 4-texel seam-fov probe: seen along a texel centre's own direction, the corrected
    lookup gives that texel; the plain lookup lands a third of a texel off."""
    # +Z face, texel (column 2, row 1): sc = 1/3, tc = -1/3 -> direction (1/3, 1/3, 1).
    d = unit([1 / 3, 1 / 3, 1.0])
    view = {
        "fov": 30.0,
        "position": list(3 * unit(d + unit([0.2, -0.1, 0.3]))),
        "target": [0, 0, 0],
    }
    row, col, refl = where_seen(view, CANVAS, d)
    want = srgb8(0.5 * refl + 0.5)
    errs = {}
    for correct in (False, True):
        out = harness.evaluate(
            "(a) => harness.directEnvScene(a)",
            {"url": "/files/small-fov.ktx2", "size": CANVAS, "view": view,
             "sphere": SPHERE_SEGMENTS, "correct": correct},
        )  # fmt: skip
        assert out["info"]["lookupScales"] == [0.75]
        img = pixels(out["pixels"], CANVAS)
        errs[correct] = int(np.abs(img[row, col, :3].astype(int) - want).max())
    print(f"lookup correction at a texel centre: {errs[False]} steps without, {errs[True]} with")
    assert errs[True] <= 2 and errs[False] >= 4, errs


SH_VIEW = {"fov": 45.0, "position": [1.0, 2.0, 2.0], "target": [0.0, 0.0, 0.0]}


def light_probe_sphere(harness: Any, url: str) -> tuple[Any, np.ndarray, list[Any]]:
    """A white Lambert sphere lit by loadLightProbe(url): the page's answer, the canvas, and
    40 sample pixels (row, col, normal) spread over the sphere's interior."""
    hit, normals, _ = sphere_hits(SH_VIEW, CANVAS)
    rows, cols = np.nonzero(interior(hit, 2))
    pick = np.linspace(0, len(rows) - 1, 40).astype(int)
    samples = [(int(rows[i]), int(cols[i]), normals[rows[i], cols[i]]) for i in pick]
    out = harness.evaluate(
        "(a) => harness.lightProbeScene(a)",
        {"url": url, "size": CANVAS, "view": SH_VIEW, "sphere": SPHERE_SEGMENTS,
         "normals": [list(n) for _, _, n in samples]},
    )  # fmt: skip
    assert out["isLightProbe"]
    return out, pixels(out["pixels"], CANVAS), samples


def test_light_probe_matches_get_irradiance_at(harness: Any, files: dict[str, bytes]) -> None:
    coefficients = [[0.9, 0.7, 0.5], [0.2, 0.05, -0.1], [0.1, 0.2, 0.05], [-0.15, 0.1, 0.2],
                    [0.05, -0.04, 0.03], [0.02, 0.06, -0.05], [-0.03, 0.02, 0.04],
                    [0.04, -0.02, 0.01], [0.06, 0.03, -0.04]]  # fmt: skip
    doc = {"coefficients": coefficients, "basis": "three.js SphericalHarmonics3"}
    files["sh.json"] = json.dumps(doc).encode()
    out, img, samples = light_probe_sphere(harness, "/files/sh.json")
    for (r, c, _), irradiance in zip(samples, out["irradiance"], strict=True):
        # White Lambert: outgoing radiance = irradiance / pi.
        want = srgb8(np.asarray(irradiance) / math.pi)
        assert np.abs(img[r, c, :3].astype(int) - want).max() <= 2, (r, c)


# A sky of two colours over a horizon band (the renderer's gradient: mix(horizon, zenith or
# ground, |y|)), whose irradiance has band-2 and higher terms.
GRADIENT = {"type": "gradient", "zenith": [0.9, 0.6, 0.2], "horizon": [0.3, 0.5, 0.4],
            "ground": [0.05, 0.2, 0.6]}  # fmt: skip
# Real orthonormal SH in three.js's order (Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22)
# and the cosine lobe's factor per band (Ramamoorthi & Hanrahan 2001): pi, 2 pi / 3, pi / 4.
SH_LOBE = np.array([math.pi] + [2 * math.pi / 3] * 3 + [math.pi / 4] * 5)


def sh_basis(d: np.ndarray) -> np.ndarray:
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x,
                     1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3 * z * z - 1),
                     1.092548 * x * z, 0.546274 * (x * x - y * y)], axis=-1)  # fmt: skip


def sky_quadrature(sky: dict[str, Any], steps: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint rule over (theta, phi): directions (M, 3) and radiance times solid angle."""
    theta = (np.arange(steps) + 0.5) * math.pi / steps
    phi = (np.arange(2 * steps) + 0.5) * math.pi / steps
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    weight = (np.sin(t) * (math.pi / steps) ** 2).reshape(-1, 1)
    if sky["type"] == "direction":
        radiance = 0.5 * d + 0.5
    else:
        y = d[:, 1:2]
        pole = np.where(y >= 0, np.asarray(sky["zenith"]), np.asarray(sky["ground"]))
        radiance = np.asarray(sky["horizon"]) + (pole - sky["horizon"]) * np.abs(y)
    return d, radiance * weight


@pytest.mark.parametrize("sky", ["direction", "gradient"])
def test_served_sh_lights_the_sphere_like_the_sky(
    harness: Any, files: dict[str, bytes], server: Any, sky: str
) -> None:
    """The `format: "sh"` document the service renders for a sky, through loadLightProbe.
    References computed here: the sky's SH projection and its exact irradiance
    E(n) = integral of L(w) max(0, n.w) dw, both by quadrature (for the direction sky also
    in closed form: E / pi = 0.5 + n / 3, linear in n, so nine coefficients hold it
    exactly). The served coefficients match the projection, getIrradianceAt matches the
    projection's irradiance, and the lit white Lambert sphere shows E / pi."""
    import httpx

    scene = {"background": GRADIENT if sky == "gradient" else {"type": "direction"}}
    r = httpx.post(
        server.url + "/cubemap", json={"format": "sh", "size": 64, "scene": scene}, timeout=60
    )
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/json")
    doc = r.json()
    assert doc["basis"] == "three.js SphericalHarmonics3"
    d, lw = sky_quadrature(scene["background"])
    projected = sh_basis(d).T @ lw  # (9, 3)
    assert np.abs(np.asarray(doc["coefficients"]) - projected).max() <= 2e-3, doc["coefficients"]
    files[f"sh-{sky}.json"] = r.content
    out, img, samples = light_probe_sphere(harness, f"/files/sh-{sky}.json")
    worst = {"getIrradianceAt": 0.0, "truncation": 0.0, "pixel": 0}
    for (row, col, n), irradiance in zip(samples, out["irradiance"], strict=True):
        exact = (lw * np.maximum(d @ n, 0.0)[:, None]).sum(axis=0) / math.pi
        if sky == "direction":
            assert np.abs(exact - (0.5 + n / 3)).max() <= 1e-4, (n, exact)
        band_limited = (sh_basis(n) * SH_LOBE) @ projected / math.pi
        got = np.asarray(irradiance) / math.pi
        worst["getIrradianceAt"] = max(worst["getIrradianceAt"], np.abs(got - band_limited).max())
        assert np.abs(got - band_limited).max() <= 1e-3, (n, got, band_limited)
        # Nine coefficients drop the sky's bands above 2: 0.0016 of E / pi here at most.
        worst["truncation"] = max(worst["truncation"], np.abs(band_limited - exact).max())
        assert np.abs(band_limited - exact).max() <= (1e-4 if sky == "direction" else 0.004)
        err = int(np.abs(img[row, col, :3].astype(int) - srgb8(exact)).max())
        worst["pixel"] = max(worst["pixel"], err)
        assert err <= 2, (row, col, img[row, col, :3], srgb8(exact))
    print(f"served SH, {sky} sky: {worst}")


def test_module_is_served_and_works_from_a_copy(harness: Any, server: Any) -> None:
    import httpx

    r = httpx.get(server.url + "/static/cubeprobe-three.js", timeout=10)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/javascript")
    assert r.content == (ROOT / "app" / "static" / "cubeprobe-three.js").read_bytes()
    # No static imports: the caller's THREE, and ktx-parse / fzstd only on demand.
    assert not [line for line in r.text.splitlines() if line.startswith("import ")]
    out = harness.evaluate("(a) => harness.fromACopy(a)", {"url": "/files/sky-zstd.ktx2"})
    assert out["isCubeTexture"] and out["info"]["levels"] == 7
    assert out["missing"] is not None  # without them, nothing next to the copy to import
