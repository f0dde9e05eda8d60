"""The preview page's image-based lighting panel in Chromium: the filter selector keeps the
request valid, the roughness slider samples the ggx chain (rough = blurrier), the diffuse
sphere shows three.js's SH irradiance of the coefficients the service returned (computed
here in numpy, independently of the page's shader), and the DDS and SH downloads."""

from __future__ import annotations

import json
import math
from typing import Any

import httpx
import numpy as np
import pytest

from tests.readers import ktx_parse, levels_from_ktx2

from .conftest import PreviewPage, Server

# three.js SphericalHarmonics3.getIrradianceAt, constant for constant (three/src/math/
# SphericalHarmonics3.js): band l's basis constant times the cosine lobe's A_l.
THREE_IRRADIANCE = [
    (0.886227, lambda x, y, z: 1.0),
    (2.0 * 0.511664, lambda x, y, z: y),
    (2.0 * 0.511664, lambda x, y, z: z),
    (2.0 * 0.511664, lambda x, y, z: x),
    (2.0 * 0.429043, lambda x, y, z: x * y),
    (2.0 * 0.429043, lambda x, y, z: y * z),
    (1.0, lambda x, y, z: 0.743125 * z * z - 0.247708),
    (2.0 * 0.429043, lambda x, y, z: x * z),
    (0.429043, lambda x, y, z: x * x - y * y),
]


def irradiance(coefficients: np.ndarray, n: np.ndarray) -> np.ndarray:
    """E(n) for (9, 3) radiance coefficients in three.js order."""
    x, y, z = n / np.linalg.norm(n)
    return sum(k * f(x, y, z) * coefficients[i] for i, (k, f) in enumerate(THREE_IRRADIANCE))


def srgb8(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear, 0.0, 1.0)
    return 255 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def centre_block(p: PreviewPage, half: int) -> np.ndarray:
    """RGB of a (2 half + 1)^2 block at the centre of the viewer canvas, as floats."""
    st = p.viewer()
    cx, cy = st["width"] // 2, st["height"] // 2
    px = p.read(cx - half, cy - half, 2 * half + 1, 2 * half + 1)
    return px[..., :3].reshape(-1, 3).astype(np.float64)


def assert_clean(p: PreviewPage) -> None:
    assert p.page.evaluate("window.__csp") == []
    assert p.log.console_errors() == []
    assert p.log.errors == []


def editor_doc(p: PreviewPage) -> dict[str, Any]:
    return dict(json.loads(p.page.input_value("#json-text")))


def test_filter_selector_keeps_the_request_valid(preview: PreviewPage) -> None:
    page = preview.page
    preview.pick("direction")
    assert page.input_value("#ctl-filter") == "none"
    assert "filter" not in editor_doc(preview)
    # ggx is a KTX2 chain: the format follows, and the PNG-only layout goes.
    page.select_option("#ctl-filter", "ggx")
    doc = editor_doc(preview)
    assert doc["filter"] == "ggx" and doc["format"] == "ktx2" and "layout" not in doc
    assert page.input_value("#ctl-format") == "ktx2"
    # Back to PNG: the ggx filter cannot stay.
    page.select_option("#ctl-format", "png")
    doc = editor_doc(preview)
    assert doc["format"] == "png" and "filter" not in doc
    assert page.input_value("#ctl-filter") == "none"
    # lambertian works in any format; none is the default and leaves the JSON.
    page.select_option("#ctl-filter", "lambertian")
    doc = editor_doc(preview)
    assert doc["filter"] == "lambertian" and doc["format"] == "png"
    page.select_option("#ctl-filter", "none")
    assert "filter" not in editor_doc(preview)
    # JSON -> form: an edit in the editor shows in the selector.
    page.fill("#json-text", json.dumps({**editor_doc(preview), "filter": "lambertian"}))
    assert page.input_value("#ctl-filter") == "lambertian"
    info = preview.render()
    assert info["format"] == "png"
    assert preview.viewer()["probes"][0]["source"].startswith("png")
    assert_clean(preview)


def test_roughness_slider_samples_the_ggx_chain(preview: PreviewPage, server: Server) -> None:
    page = preview.page
    preview.pick("direction")  # L = 0.5 + 0.5 d, 64 texels, seam fov
    page.select_option("#ctl-filter", "ggx")
    page.select_option("#ctl-pixel", "rgba16f")
    info = preview.render()
    assert info["format"] == "ktx2"
    probe = preview.viewer()["probes"][0]
    assert probe["filter"] == "ggx" and probe["levels"] == 7 and probe["pixel"] == "rgba16f"
    assert page.is_enabled("#opt-roughness")
    page.evaluate("cubeprobeViewer.setMode('mirror')")
    page.evaluate("cubeprobeViewer.setFov(40)")  # the unit sphere fills most of the height
    page.evaluate("cubeprobeViewer.lookAt([0.3, -0.2, -1])")
    half = preview.viewer()["height"] // 6
    spread = {}
    for r in (0.0, 0.25, 0.5, 1.0):
        page.evaluate(f"cubeprobeViewer.setRoughness({r})")
        assert preview.viewer()["roughness"] == r
        block = centre_block(preview, half)
        spread[r] = float(block.var(axis=0).sum())
        if r == 0.0:
            # Level 0 is the radiance: the sphere's centre mirrors the sky back at the camera.
            fwd = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])
            centre = centre_block(preview, 1).mean(axis=0)
            assert np.abs(centre - srgb8(0.5 - 0.5 * fwd)).max() < 4, centre
        if r == 1.0:
            # Roughness 1 is the 1x1 level, one value on all six faces: the sky's mean, 0.5.
            assert np.abs(block.mean(axis=0) - srgb8(np.full(3, 0.5))).max() < 4, block.mean(0)
    assert page.inner_text("#opt-roughness-value") == "1.00"
    # Rougher is blurrier, level by level, and roughness 1 is flat.
    assert spread[0.0] > spread[0.25] > spread[0.5] > spread[1.0], spread
    assert spread[1.0] < 0.01 * spread[0.0] and spread[1.0] < 2.0, spread
    # The slider picks the level the file records for that roughness: with nearest texels, the
    # sphere's centre shows exactly one texel of it (read here with ktx-parse). The look is
    # chosen so that the mirrored direction, with the 7/8 seam lookup correction of the 8x8
    # level, falls on the centre of texel (row 2, column 5) of face +Z.
    data = httpx.get(server.url + info["url"], timeout=30).content
    record = json.loads(
        next(e["value"] for e in ktx_parse(data)["keyValue"] if e["key"] == "cubeprobe.filter")
    )
    level = next(lev["level"] for lev in record["levels"] if lev["roughness"] == 0.5)
    texels = levels_from_ktx2(data)[level].astype(np.float64)
    n = texels.shape[1]
    assert n == 8
    t = (2 * (5 + 0.5) / n - 1) / ((n - 1) / n)  # sc / ma for column 5; tc / ma = -t, row 2
    mirrored = np.array([t, t, 1.0])  # face +Z: sc = x, tc = -y
    page.check("#opt-nearest")
    page.evaluate(f"cubeprobeViewer.lookAt({(-mirrored).tolist()})")
    page.evaluate("cubeprobeViewer.setRoughness(0.5)")
    got = centre_block(preview, 1).mean(axis=0)
    want = srgb8(texels[4, 2, 5, :3])
    assert np.abs(got - want).max() < 1.5, (got, want)
    page.uncheck("#opt-nearest")
    page.evaluate("cubeprobeViewer.lookAt([0.3, -0.2, -1])")
    preview.screenshot("ibl-mirror-ggx-roughness-0.5")  # for a person to look at
    # A plain probe has no chain: the slider does not apply.
    page.select_option("#ctl-filter", "none")
    preview.render()
    assert preview.viewer()["probes"][0]["filter"] is None
    assert page.is_disabled("#opt-roughness")
    assert_clean(preview)


@pytest.mark.parametrize("example", ["direction", "markers"])
def test_diffuse_sphere_shows_three_js_irradiance_of_the_served_sh(
    preview: PreviewPage, server: Server, example: str
) -> None:
    """The direction sky holds bands 0 and 1 only; the six coloured axis markers put light
    in band 2 as well, so every term of the formula shows."""
    page = preview.page
    preview.pick(example)
    preview.render()
    page.click('.seg label:has(input[value="diffuse"])')
    page.wait_for_function(
        "() => { const s = cubeprobeViewer.state(); return !s.busy && s.sh.loaded; }"
    )
    st = preview.viewer()
    assert st["mode"] == "diffuse" and st["sh"]["error"] is None
    # The same probe as SH, asked for here: the page must have shown these coefficients.
    request = {**editor_doc(preview), "format": "sh"}
    made = httpx.post(
        server.url + "/cubemap", json=request, headers={"Accept": "application/json"}, timeout=60
    )
    assert made.status_code == 201, made.text
    assert made.json()["key"] == st["sh"]["key"]
    doc = httpx.get(server.url + made.json()["url"], timeout=30).json()
    coefficients = np.asarray(doc["coefficients"], dtype=np.float64)
    assert coefficients.shape == (9, 3)
    page.evaluate("cubeprobeViewer.setFov(40)")
    for look in ([0, 0, -1], [1, 0.3, 0.2], [-0.4, 0.9, 0.5], [0.2, -1, -0.6], [-1, -0.2, 1]):
        page.evaluate(f"cubeprobeViewer.lookAt({look})")
        got = centre_block(preview, 1).mean(axis=0)
        # The sphere's centre faces the camera: its normal is -forward.
        n = -np.asarray(look, dtype=np.float64)
        n /= np.linalg.norm(n)
        want = srgb8(np.maximum(irradiance(coefficients, n), 0.0) / math.pi)
        assert np.abs(got - want).max() < 2.5, (look, got, want)
        if example == "direction":
            # The direction sky's irradiance is known in closed form: 0.5 + n / 3.
            assert np.abs(got - srgb8(0.5 + n / 3)).max() < 4, (look, got)
    preview.screenshot(f"ibl-diffuse-sh-{example}")
    assert_clean(preview)


def test_dds_and_sh_downloads(preview: PreviewPage, server: Server) -> None:
    page = preview.page
    preview.pick("direction")
    page.select_option("#ctl-filter", "ggx")  # the SH and DDS variants must drop it
    preview.render()
    labels = page.eval_on_selector_all("#downloads a", "as => as.map(a => a.textContent)")
    assert "DDS · RGBA16F, mips" in labels and "SH · 9 coefficients (JSON)" in labels
    expected = {
        "DDS · RGBA16F, mips": (".dds", "image/vnd-ms.dds"),
        "SH · 9 coefficients (JSON)": (".json", "application/json"),
    }
    for label, (ext, media) in expected.items():
        link = page.locator("#downloads a", has_text=label)
        with page.expect_download(timeout=60_000) as download:
            link.click()
        name = download.value.suggested_filename
        assert name.endswith(ext) and name.startswith("probe-64-"), name
        href = link.get_attribute("href")
        assert href and href.startswith("/cubemap/"), href
        r = httpx.get(server.url + href, timeout=30)
        assert r.status_code == 200
        assert r.headers["content-type"].split(";")[0] == media
        if ext == ".dds":
            assert r.content[:4] == b"DDS "
        else:
            assert np.asarray(r.json()["coefficients"]).shape == (9, 3)
    assert_clean(preview)
