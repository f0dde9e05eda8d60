"""The HDR background control in Chromium: an .exr picked in the page goes to POST /images,
the editor's scene.background becomes that image, and the render shows it (the direction
sky written as an equirect, against the analytic sky); a refused file shows its problem."""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import OpenEXR

from tests.analytic import direction_sky, equirect_directions, srgb8
from tests.readers import faces_from_image, png_pixels

from .conftest import WAIT_MS, PreviewPage, Server


def _pick_hdr(p: PreviewPage, path: Path) -> dict[str, Any]:
    before = p.page.evaluate("cubeprobePage.state().hdr.done")
    p.page.set_input_files("#hdr-file", str(path))
    p.page.wait_for_function(
        "(n) => cubeprobePage.state().hdr.done > n", arg=before, timeout=WAIT_MS
    )
    return dict(p.page.evaluate("cubeprobePage.state().hdr"))


def _direction_exr(path: Path, h: int = 64) -> bytes:
    rgb = (0.5 + 0.5 * equirect_directions(2 * h, h)).astype(np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    out = io.BytesIO()
    with OpenEXR.File(header, {"RGB": rgb}) as f:
        f.write(out)
    path.write_bytes(out.getvalue())
    return out.getvalue()


def test_upload_hdr_image_sets_the_background_and_renders_it(
    preview: PreviewPage, server: Server, tmp_path: Path
) -> None:
    page = preview.page
    preview.pick("direction")
    data = _direction_exr(tmp_path / "sky.exr")
    up = _pick_hdr(preview, tmp_path / "sky.exr")
    assert up["error"] is None, up["error"]
    assert up["info"]["id"] == hashlib.sha256(data).hexdigest()
    assert up["info"]["layout"] == "equirect"
    assert page.get_attribute("#hdr-status", "data-kind") == "ok"
    assert "EXR 128×64 (equirect, linear)" in page.inner_text("#hdr-status")
    doc = json.loads(page.input_value("#json-text"))
    assert doc["scene"]["background"] == {
        "type": "image", "image": up["info"]["id"], "rotation": 0, "intensity": 1,
    }  # fmt: skip
    doc.update(size=16, seam="fov", format="png", layout="cross-horizontal")
    page.fill("#json-text", json.dumps(doc, indent=2))
    result = preview.render()
    png = httpx.get(server.url + result["url"], timeout=30).content
    faces = faces_from_image(png_pixels(png), "cross-horizontal")[..., :3].astype(int)
    assert not doc["scene"]["objects"]  # the direction example: nothing but the sky
    assert np.abs(faces - srgb8(direction_sky(16, "fov"))).max() <= 1
    assert preview.log.errors == [] and page.evaluate("window.__csp") == []


def test_a_refused_hdr_image_shows_its_problem(preview: PreviewPage, tmp_path: Path) -> None:
    page = preview.page
    before = page.input_value("#json-text")
    bad = tmp_path / "broken.hdr"
    bad.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n\x02\x02")  # truncated
    up = _pick_hdr(preview, bad)
    assert up["error"]["status"] == 422, up["error"]
    status = page.inner_text("#hdr-status")
    assert status.startswith("broken.hdr was refused: 422 ") and "body" in status
    assert page.get_attribute("#hdr-status", "data-kind") == "error"
    assert page.input_value("#json-text") == before
    other = tmp_path / "notes.txt"
    other.write_text("not an image")
    up = _pick_hdr(preview, other)
    assert "not a .hdr, .exr or .png file" in up["error"]["detail"]
