"""The preview page in a real headless Chromium (WebGL2 on SwiftShader): it loads cleanly under
the CSP, renders through the service, its viewer shows the probe the right way round, errors
appear inline, and the seam comparison shows what the 'fov' trick buys."""

from __future__ import annotations

import io
import math
import re
from typing import Any

import httpx
import numpy as np
import pytest
from PIL import Image

from .conftest import SCREENSHOTS, PreviewPage, Server, open_preview, run_server

AXES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
MARKER_COLOURS = [
    (255, 0, 0),
    (0, 255, 0),
    (0, 0, 255),
    (255, 255, 0),
    (255, 0, 255),
    (0, 255, 255),
]
# Cell (row, column) of each face in the horizontal cross, face order +X, -X, +Y, -Y, +Z, -Z.
CROSS_CELLS = [(1, 2), (1, 0), (0, 1), (2, 1), (1, 1), (1, 3)]


def srgb8(linear: float) -> float:
    c = min(1.0, max(0.0, linear))
    return 255 * (12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055)


def sky_colour(d: tuple[float, ...]) -> list[float]:
    """What the direction-debug sky shows toward d: sRGB of 0.5 * d + 0.5."""
    n = math.sqrt(sum(c * c for c in d))
    return [srgb8(0.5 * c / n + 0.5) for c in d]


def centre_colour(p: PreviewPage, half: int = 2) -> np.ndarray:
    """Mean RGB of a small block at the centre of the viewer canvas."""
    st = p.viewer()
    cx, cy = st["width"] // 2, st["height"] // 2
    px = p.read(cx - half, cy - half, 2 * half + 1, 2 * half + 1).reshape(-1, 4)
    return px[:, :3].mean(axis=0)


def test_page_loads_clean_offline_and_under_the_csp(preview: PreviewPage, server: Server) -> None:
    page = preview.page
    response = httpx.get(server.url + "/", timeout=10)
    assert response.status_code == 200
    csp = response.headers["content-security-policy"]
    assert "script-src 'self'" in csp and "unsafe-inline" not in csp and "unsafe-eval" not in csp
    page.wait_for_timeout(300)  # let late messages (favicon, readyz) arrive
    assert preview.log.console_errors() == []
    assert preview.log.errors == []
    assert preview.log.failed == []
    assert page.evaluate("window.__csp") == []
    # Everything the page loaded came from the service itself.
    assert preview.log.requests
    for url in preview.log.requests:
        assert url.startswith(server.url + "/"), url
    titles = page.eval_on_selector_all("#example-select option", "os => os.map(o => o.value)")
    assert {"demo", "direction", "markers", "room"} <= set(titles)
    # WebGL2 came up (no "No viewer" message) and the demo request is in the editor.
    assert "No viewer" not in page.inner_text("#viewer-status")
    assert '"size": 256' in page.input_value("#json-text")
    assert page.input_value("#ctl-size") == "256"


def test_example_and_render_show_cross_key_and_facts(preview: PreviewPage) -> None:
    page = preview.page
    preview.pick("markers")
    assert page.input_value("#ctl-size") == "64"
    info = preview.render()
    assert re.fullmatch(r"[0-9a-f]{64}", info["key"])
    assert page.inner_text("#result-key") == info["key"]
    assert page.get_attribute("#result-bytes", "data-bytes") == str(info["bytes"])
    assert info["cache"] in ("hit", "miss")  # an earlier test may have rendered it already
    assert page.inner_text("#result-cache") == info["cache"]  # the page shows the answer
    assert "ms render" in page.inner_text("#result-render-ms")
    assert page.is_hidden("#progress")
    # The cross image: a 4x3 grid of 64-texel faces, decoded by the browser.
    size = page.evaluate(
        "() => { const i = document.querySelector('#result-image');"
        " return [i.complete, i.naturalWidth, i.naturalHeight]; }"
    )
    assert size == [True, 256, 192]
    # Download links: this result directly, the other formats on demand.
    hrefs = page.eval_on_selector_all("#downloads a", "as => as.map(a => a.getAttribute('href'))")
    assert info["url"] in hrefs and len(hrefs) == 8  # downloads.js FORMATS: 8 lines
    # An on-demand link renders that format, then downloads it.
    with page.expect_download(timeout=30_000) as download:
        page.click('#downloads a:text("KTX2 · RGBA8 sRGB")')
    name = download.value.suggested_filename
    assert name.endswith(".ktx2") and name.startswith("probe-64-rgba8-"), name
    # Ctrl+Enter renders too; the same request again is a cache hit with the same key.
    page.focus("#json-text")
    before = page.evaluate("cubeprobePage.state().renders")
    page.keyboard.press("Control+Enter")
    page.wait_for_function("(n) => cubeprobePage.state().renders > n", arg=before)
    again = page.evaluate("cubeprobePage.state().info")
    assert again["key"] == info["key"] and again["cache"] == "hit"
    assert page.inner_text("#result-cache") == "hit"


def test_viewer_looks_toward_each_marker(preview: PreviewPage, server: Server) -> None:
    preview.pick("markers")
    info = preview.render()
    png = httpx.get(server.url + info["url"], timeout=30)
    cross = np.asarray(Image.open(io.BytesIO(png.content)).convert("RGBA"))
    n = info["size"]
    preview.page.evaluate("cubeprobeViewer.setFov(40)")
    seen = []
    for f, axis in enumerate(AXES):
        preview.page.evaluate(f"cubeprobeViewer.lookAt({list(axis)})")
        got = centre_colour(preview)
        r, c = CROSS_CELLS[f]
        face_centre = cross[
            r * n + n // 2 - 2 : r * n + n // 2 + 2, c * n + n // 2 - 2 : c * n + n // 2 + 2, :3
        ]
        want = face_centre.reshape(-1, 3).mean(axis=0)
        assert np.abs(want - MARKER_COLOURS[f]).max() < 4, (axis, want)  # the file itself
        assert np.abs(got - want).max() < 6, (axis, got, want)  # the viewer shows it there
        seen.append(tuple(np.round(got)))
    assert len(set(seen)) == 6  # six different, non-blank colours
    # The whole canvas is not one colour (it draws a scene, not a clear colour).
    st = preview.viewer()
    px = preview.read(0, 0, st["width"], st["height"]).reshape(-1, 4)[:, :3]
    assert px.std(axis=0).max() > 10


@pytest.mark.parametrize("fmt", ["png", "ktx2", "ktx2-rgba16f-mips-zstd"])
def test_viewer_orientation_matches_the_direction_sky(preview: PreviewPage, fmt: str) -> None:
    """Off-axis directions, through the cross PNG and through the KTX2 paths (sRGB bytes, and
    half floats with mips and zstd), seamless and per-face: any flip or face mix-up would show
    a different colour."""
    page = preview.page
    preview.pick("direction")
    page.select_option("#ctl-format", fmt[:4].rstrip("-"))
    text = page.input_value("#json-text")
    if fmt.startswith("ktx2"):
        assert '"format": "ktx2"' in text
        assert '"layout"' not in text and page.is_disabled("#ctl-layout")
    else:
        assert '"format": "png"' in text and page.is_disabled("#ctl-pixel")
    if fmt == "ktx2-rgba16f-mips-zstd":
        page.select_option("#ctl-pixel", "rgba16f")
        page.check("#ctl-mipmaps")
        page.select_option("#ctl-supercompression", "zstd")
        text = page.input_value("#json-text")
        assert '"mipmaps": true' in text and '"supercompression": "zstd"' in text
    info = preview.render()
    assert info["format"] == fmt[:4].rstrip("-")
    probe = preview.viewer()["probes"][0]
    assert probe["seam"] == "fov" and probe["size"] == 64
    if fmt == "ktx2-rgba16f-mips-zstd":
        assert probe["pixel"] == "rgba16f" and probe["levels"] == 7
    directions = [
        (1, 0.2, 0.3),
        (-0.3, 0.8, 0.4),
        (0.5, -0.5, -0.9),
        (-1, -0.3, 0.6),
        (0.2, -1, 0.1),
    ]
    for per_face in (False, True):
        page.evaluate(f"cubeprobeViewer.setPerFace({str(per_face).lower()})")
        for d in directions:
            page.evaluate(f"cubeprobeViewer.lookAt({list(d)})")
            got = centre_colour(preview, half=1)
            assert np.abs(got - sky_colour(d)).max() < 4, (fmt, per_face, d, got, sky_colour(d))


def test_progress_shows_a_spinner_with_elapsed_time(
    browser: Any, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Against a server whose workers sleep 1.5 s before each render (a testing setting)."""
    tmp = tmp_path_factory.mktemp("slow")
    with run_server(tmp, workers="1", test_render_delay_s="1.5") as slow:
        with open_preview(browser, slow.url) as p:
            page = p.page
            p.pick("markers")
            page.click("#render-btn")
            page.locator("#progress .spinner").wait_for(state="visible")
            assert page.is_disabled("#render-btn")
            page.wait_for_function(
                "() => parseFloat(document.querySelector('#elapsed').textContent) >= 0.5"
            )
            assert page.inner_text("#elapsed").endswith(" s")
            page.wait_for_function("(n) => cubeprobePage.state().renders > n", arg=0)
            assert page.is_hidden("#progress") and page.is_enabled("#render-btn")
            assert re.fullmatch(r"[0-9a-f]{64}", page.inner_text("#result-key"))
            # Cancel: the page stops waiting and stays usable.
            page.fill("#ctl-size", "24")
            page.click("#render-btn")
            page.locator("#progress").wait_for(state="visible")
            page.click("#cancel-btn")
            page.wait_for_function("(n) => cubeprobePage.state().renders > n", arg=1)
            assert page.inner_text("#status") == "Cancelled."
            assert page.is_hidden("#progress") and page.is_enabled("#render-btn")
            assert p.log.errors == [] and p.log.dialogs == []


def test_bad_size_is_shown_inline_and_the_page_stays_usable(preview: PreviewPage) -> None:
    page = preview.page
    preview.pick("markers")
    page.fill("#ctl-size", "0")
    assert '"size": 0,' in page.input_value("#json-text")
    state = preview.click_render()
    assert state["error"]["status"] == 422
    assert any(q["kind"] == "field" and q["path"] == "size" for q in state["problems"])
    # Next to the field in the editor: on the line of "size", in the notes layer.
    note = page.locator('.notes .inline-error[data-field="size"]')
    note.wait_for(state="visible")
    assert "size" in note.inner_text()
    lines = page.input_value("#json-text").split("\n")
    size_line = next(i + 1 for i, line in enumerate(lines) if '"size"' in line)
    assert note.locator("xpath=..").get_attribute("data-line") == str(size_line)
    # And under the form control; no alert was raised.
    assert "must be at least 1" in page.inner_text('.control-error[data-for="size"]')
    assert preview.log.dialogs == []
    assert page.get_attribute("#status", "data-kind") == "error"
    # Fixing the value clears the error; the page renders again.
    page.fill("#ctl-size", "16")
    assert page.locator('.notes .inline-error[data-field="size"]').count() == 0
    info = preview.render()
    assert info["size"] == 16
    assert page.inner_text("#result-key") == info["key"]
    # Only the expected 422 reached the console (Chromium logs failed fetches there).
    assert preview.log.console_errors(allow=("422",)) == []
    assert preview.log.errors == []


def test_syntax_error_is_shown_at_its_character(preview: PreviewPage) -> None:
    page = preview.page
    preview.pick("markers")
    text = page.input_value("#json-text")
    broken = text.replace('"size": 64,', '"size": 64', 1)  # drop a comma (line 2)
    page.fill("#json-text", broken)
    note = page.locator(".notes .inline-error.syntax")
    note.wait_for(state="visible")
    assert "expected ',' or '}'" in note.inner_text()
    assert note.locator("xpath=..").get_attribute("data-line") == "3"  # found at the next key
    assert page.locator(".marks .caret").count() == 1
    requests = len(preview.log.requests)
    state = preview.click_render()
    assert len(preview.log.requests) == requests  # nothing was sent
    assert state["problems"][0]["kind"] == "syntax"
    page.fill("#json-text", text)
    assert page.locator(".notes .inline-error").count() == 0
    assert preview.log.console_errors() == [] and preview.log.dialogs == []


def _edge_jump(p: PreviewPage, vp: dict[str, int], vertical: bool, offset: int = 3) -> float:
    """Mean |RGB difference| between pixels `offset` px either side of the viewport's centre
    line (where the face edge is when looking straight at it), over the middle half."""
    cx, cy = vp["x"] + vp["w"] // 2, vp["y"] + vp["h"] // 2
    if vertical:
        y0, h = vp["y"] + vp["h"] // 4, vp["h"] // 2
        a = p.read(cx - offset, y0, 1, h).reshape(-1, 4)[:, :3]
        b = p.read(cx + offset - 1, y0, 1, h).reshape(-1, 4)[:, :3]
    else:
        x0, w = vp["x"] + vp["w"] // 4, vp["w"] // 2
        a = p.read(x0, cy - offset, w, 1).reshape(-1, 4)[:, :3]
        b = p.read(x0, cy + offset - 1, w, 1).reshape(-1, 4)[:, :3]
    return float(np.abs(a.astype(float) - b.astype(float)).sum(axis=1).mean())


def test_seam_split_shows_the_fov_trick_under_per_face_filtering(preview: PreviewPage) -> None:
    page = preview.page
    preview.pick("direction")
    preview.render()
    page.evaluate("cubeprobeViewer.setSplit(true, 8)")
    preview.wait_viewer(split=True)
    probes = preview.viewer()["probes"]
    assert [(q["seam"], q["size"]) for q in probes] == [("fov", 8), ("none", 8)]
    page.evaluate("cubeprobeViewer.setPerFace(true)")
    page.evaluate("cubeprobeViewer.setFov(60)")
    results: dict[str, Any] = {}
    # A vertical edge (+X | +Z) and a horizontal one (+Z above is +Y).
    for name, look, vertical in (("x|z", [1, 0, 1], True), ("z|y", [0, 1, 1], False)):
        page.evaluate(f"cubeprobeViewer.lookAt({look})")
        fov_vp, none_vp = page.evaluate("cubeprobeViewer.viewports()")
        jump_fov = _edge_jump(preview, fov_vp, vertical)
        jump_none = _edge_jump(preview, none_vp, vertical)
        results[name] = (jump_fov, jump_none)
        assert jump_none > 4 * max(jump_fov, 0.5), results
        assert jump_none > 5, results  # a visible step (RGB sum), not noise
    # The error view (|per-face - seamless|, x8) is black for 'fov' and lights up the edges
    # for 'none'.
    page.evaluate("cubeprobeViewer.setError(true)")
    page.evaluate("cubeprobeViewer.lookAt([1, 0.7, 1])")
    means = []
    for vp in page.evaluate("cubeprobeViewer.viewports()"):
        px = preview.read(vp["x"], vp["y"], vp["w"], vp["h"]).reshape(-1, 4)[:, :3]
        means.append(float(px.astype(float).sum(axis=1).mean()))
    assert means[0] < 1 and means[1] > 10 * max(means[0], 0.5), means
    page.evaluate("cubeprobeViewer.setError(false)")
    # Seamless filtering (what WebGL2 does by itself) hides most of it for 'none' as well.
    page.evaluate("cubeprobeViewer.setPerFace(false)")
    page.evaluate("cubeprobeViewer.lookAt([1, 0, 1])")
    fov_vp, none_vp = page.evaluate("cubeprobeViewer.viewports()")
    assert _edge_jump(preview, none_vp, True) < results["x|z"][1] / 2


SHOT_NAMES = (
    "room-skybox",
    "room-mirror-sphere",
    "inline-422",
    "seam-split-direction-sky-per-face",
    "seam-split-error-view",
)


def test_screenshots(preview: PreviewPage) -> None:
    """PNGs of the page for a person to look at, under test-output/screenshots/."""
    page = preview.page
    shots = []
    preview.pick("room")
    preview.render()
    page.evaluate("cubeprobeViewer.lookAt([-0.8, -0.15, -1])")
    shots.append(preview.screenshot("01-room-skybox"))
    page.click('.seg label:has(input[value="mirror"])')
    page.evaluate("cubeprobeViewer.lookAt([0.4, -0.3, -1])")
    shots.append(preview.screenshot("02-room-mirror-sphere"))
    page.click('.seg label:has(input[value="sky"])')
    preview.pick("markers")
    page.fill("#ctl-size", "0")
    preview.click_render()
    page.locator('.notes .inline-error[data-field="size"]').wait_for(state="visible")
    shots.append(preview.screenshot("03-inline-422"))
    preview.pick("direction")
    preview.render()
    page.check("#opt-perface")
    page.check("#opt-split")
    preview.wait_viewer(split=True)
    page.evaluate("cubeprobeViewer.setFov(100)")
    page.evaluate("cubeprobeViewer.lookAt([1, 0.7, 1])")
    shots.append(preview.screenshot("04-seam-split-direction-sky-per-face"))
    page.check("#opt-error")
    shots.append(preview.screenshot("05-seam-split-error-view"))
    for path in shots:
        img = Image.open(path)
        assert img.size == (1500, 950)
        assert np.asarray(img.convert("RGB")).std() > 10  # not a blank page
    assert [p.name for p in shots] == [f"0{i}-{n}.png" for i, n in enumerate(SHOT_NAMES, 1)]
    assert {p.name for p in shots} <= {p.name for p in SCREENSHOTS.glob("0*.png")}
