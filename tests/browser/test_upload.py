"""The glTF upload panel in Chromium: files by picker and by drag and drop, a .gltf packed with
its .bin and images in the page, POST /scenes, what it answered, the editor's scene and probe
position, a refused file's problem shown plainly, and a render of the uploaded scene."""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from PIL import Image

from .conftest import WAIT_MS, PreviewPage, Server
from .gltf_files import MAKE_FILES, ORIENTATION, TEXCOORD_FILES, data_uri_bytes, triples


def _wait_upload(p: PreviewPage, before: int) -> dict[str, Any]:
    p.page.wait_for_function(
        "(n) => cubeprobePage.state().upload.done > n", arg=before, timeout=WAIT_MS
    )
    return dict(p.page.evaluate("cubeprobePage.state().upload"))


def _drop(p: PreviewPage, paths: list[Path]) -> dict[str, Any]:
    before = p.page.evaluate("cubeprobePage.state().upload.done")
    dt = p.page.evaluate_handle(
        f"(files) => {{ const dt = new DataTransfer();"
        f" for (const f of ({MAKE_FILES})(files)) dt.items.add(f); return dt; }}",
        triples(paths),
    )
    p.page.dispatch_event("#gltf-drop", "dragover", {"dataTransfer": dt})
    p.page.dispatch_event("#gltf-drop", "drop", {"dataTransfer": dt})
    return _wait_upload(p, before)


def _pick(p: PreviewPage, paths: list[Path]) -> dict[str, Any]:
    before = p.page.evaluate("cubeprobePage.state().upload.done")
    p.page.set_input_files("#gltf-files", [str(x) for x in paths])
    return _wait_upload(p, before)


def _editor(p: PreviewPage) -> dict[str, Any]:
    return dict(json.loads(p.page.input_value("#json-text")))


def _non_background_fraction(png: bytes, background: tuple[int, int, int]) -> float:
    cross = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    n = cross.shape[1] // 4
    # The six face cells of the horizontal cross (the empty cells are transparent black).
    cells = [(1, 0), (1, 1), (1, 2), (1, 3), (0, 1), (2, 1)]
    faces = np.concatenate(
        [cross[r * n : (r + 1) * n, c * n : (c + 1) * n].reshape(-1, 3) for r, c in cells]
    )
    return float((np.abs(faces - np.array(background)).max(axis=1) > 8).mean())


def outside(bounds: dict[str, list[float]]) -> list[float]:
    """Where the page puts the probe after an upload: in front of the bounds (+Z) at 1.5
    times the bounding sphere's radius from their centre, beyond the box whatever its shape."""
    lo, hi = np.asarray(bounds["min"]), np.asarray(bounds["max"])
    r = float(np.linalg.norm(hi - lo) / 2)
    return ((lo + hi) / 2 + [0.0, 0.0, r + max(0.5 * r, 0.1)]).tolist()


def inside(p: list[float], bounds: dict[str, list[float]]) -> bool:
    return bool(np.all(np.asarray(p) >= bounds["min"]) and np.all(np.asarray(p) <= bounds["max"]))


def test_picker_uploads_a_glb_and_the_render_shows_it(preview: PreviewPage, server: Server) -> None:
    page = preview.page
    preview.pick("markers")
    up = _pick(preview, [ORIENTATION])
    assert up["error"] is None, up["error"]
    info = up["info"]
    assert info["id"] == hashlib.sha256(ORIENTATION.read_bytes()).hexdigest()
    assert info["triangles"] == 524
    # What the upload answered is shown.
    facts = page.inner_text("#gltf-facts")
    assert info["id"] in facts and "524" in facts
    assert page.inner_text('#gltf-facts dd[data-fact="materials"]') == str(info["materials"])
    assert page.get_attribute("#gltf-status", "data-kind") == "ok"
    # The editor's scene names the file; the probe sits in front of it, outside its bounds.
    doc = _editor(preview)
    assert doc["scene"]["gltf"] == info["id"]
    assert "objects" not in doc["scene"]  # the example's markers are dropped by default
    assert np.allclose(doc["position"], outside(info["bounds"]), rtol=1e-5, atol=1e-6)
    assert not inside(doc["position"], info["bounds"])
    assert [float(page.input_value(f"#ctl-pos-{a}")) for a in "xyz"] == doc["position"]
    # Render it on a black sky with a bright ambient: the arrows show, seen from outside.
    doc["scene"]["background"] = {"type": "color", "color": [0, 0, 0]}
    doc["scene"]["ambient"] = [1, 1, 1]
    doc["size"] = 32
    page.fill("#json-text", json.dumps(doc, indent=2))
    result = preview.render()
    preview.screenshot("06-gltf-upload-and-render")
    png = httpx.get(server.url + result["url"], timeout=30).content
    assert _non_background_fraction(png, (0, 0, 0)) > 0.02
    # The same file again: already stored, same id.
    again = _pick(preview, [ORIENTATION])
    assert again["info"]["id"] == info["id"]
    assert page.inner_text("#gltf-status").startswith("Already stored")
    assert preview.log.errors == [] and preview.log.console_errors() == []
    assert page.evaluate("window.__csp") == []


def _cross_face(png: bytes, row: int, col: int) -> np.ndarray:
    cross = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    n = cross.shape[1] // 4
    return cross[row * n : (row + 1) * n, col * n : (col + 1) * n]


def test_the_default_probe_sees_damaged_helmet_from_outside(
    preview: PreviewPage, server: Server
) -> None:
    """The bounds' centre is inside DamagedHelmet: the page puts the probe in front of it.
    From there the -Z face sees the helmet and the +Z face (looking away) only the sky."""
    helmet = ORIENTATION.parent.parent / "DamagedHelmet" / "DamagedHelmet.glb"
    assert helmet.is_file(), "the shared Khronos samples are missing (../shared/gltf)"
    info = _pick(preview, [helmet])["info"]
    doc = _editor(preview)
    assert np.allclose(doc["position"], outside(info["bounds"]), rtol=1e-5, atol=1e-6)
    assert not inside(doc["position"], info["bounds"])
    doc["scene"]["background"] = {"type": "color", "color": [0, 0, 0]}
    doc["scene"]["ambient"] = [1, 1, 1]
    doc["size"] = 32
    preview.page.fill("#json-text", json.dumps(doc, indent=2))
    png = httpx.get(server.url + preview.render()["url"], timeout=30).content
    seen = lambda face: (np.abs(face).max(axis=-1) > 8).mean()  # noqa: E731
    assert seen(_cross_face(png, 1, 3)) > 0.05  # -Z: the helmet
    assert seen(_cross_face(png, 1, 1)) == 0  # +Z: the black sky, nothing of the helmet
    assert preview.log.errors == []


def test_drop_uploads_a_gltf_with_its_bin_and_image(preview: PreviewPage, server: Server) -> None:
    up = _drop(preview, TEXCOORD_FILES)
    assert up["error"] is None, up["error"]
    info = up["info"]
    assert info["triangles"] == 10
    doc = _editor(preview)
    assert doc["scene"]["gltf"] == info["id"]
    assert np.allclose(doc["position"], outside(info["bounds"]), rtol=1e-5, atol=1e-6)
    assert not inside(doc["position"], info["bounds"])
    # What was stored is the packed, self-contained glTF, with the .bin's bytes inside.
    stored = httpx.get(f"{server.url}/scenes/{info['id']}/file", timeout=30)
    assert stored.status_code == 200
    assert hashlib.sha256(stored.content).hexdigest() == info["id"]
    gltf = json.loads(stored.content)
    assert data_uri_bytes(gltf["buffers"][0]["uri"])[1] == TEXCOORD_FILES[1].read_bytes()
    assert "packed with" in preview.page.inner_text('#gltf-facts dd[data-fact="file"]')


def test_refused_files_show_their_problem_and_leave_the_editor(
    preview: PreviewPage, tmp_path: Path
) -> None:
    page = preview.page
    preview.pick("markers")
    before = page.input_value("#json-text")
    # A GLB header with a broken chunk: the service's 422, shown plainly.
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"glTF" + (2).to_bytes(4, "little") + (40).to_bytes(4, "little") + b"\0" * 28)
    up = _pick(preview, [bad])
    assert up["error"]["status"] == 422, up["error"]
    status = page.inner_text("#gltf-status")
    assert status.startswith("broken.glb was refused: 422 ") and up["error"]["detail"] in status
    assert page.get_attribute("#gltf-status", "data-kind") == "error"
    assert page.is_hidden("#gltf-facts")
    assert page.input_value("#json-text") == before
    preview.screenshot("07-gltf-upload-refused")
    # A .gltf without its .bin: the page says which file it needs and sends nothing.
    requests = len(preview.log.requests)
    up = _drop(preview, [TEXCOORD_FILES[0]])
    assert "TextureCoordinateTest.bin" in up["error"]["detail"]
    assert len(preview.log.requests) == requests
    assert page.input_value("#json-text") == before
    assert preview.log.dialogs == [] and preview.log.errors == []
    assert preview.log.console_errors(allow=("422",)) == []


def test_a_reload_shows_the_editors_stored_scene(preview: PreviewPage) -> None:
    """The saved request names an uploaded scene: after a reload the panel shows its summary;
    once the scene is gone, it says so."""
    page = preview.page
    info = _pick(preview, [ORIENTATION])["info"]
    preview.open()
    page.wait_for_function("() => cubeprobePage.state().upload.info !== null")
    assert page.inner_text('#gltf-facts dd[data-fact="id"]') == info["id"]
    assert page.inner_text('#gltf-facts dd[data-fact="triangles"]') == "524"
    doc = _editor(preview)
    doc["scene"]["gltf"] = "0" * 64
    page.fill("#json-text", json.dumps(doc))
    preview.open()
    page.wait_for_function("() => document.querySelector('#gltf-status').dataset.kind === 'error'")
    assert "does not have" in page.inner_text("#gltf-status")
    assert preview.log.errors == []


def test_the_scene_goes_into_the_editors_request(preview: PreviewPage) -> None:
    """withScene: the id replaces the file, the long form keeps its lights choice, the
    editor's objects go unless kept, an empty scene's bounds leave the position alone."""
    got = preview.page.evaluate(
        """async () => {
          const { withScene } = await import('/static/js/upload.js');
          const info = { id: 'b'.repeat(64), bounds: { min: [0, 1, -4], max: [2, 3, 4] } };
          const gltf = { id: 'a'.repeat(64), scene: 2, lights: false };
          const doc = { size: 8, position: [9, 9, 9],
            scene: { ambient: [1, 1, 1], objects: [{ type: 'sphere' }], gltf } };
          const empty = { ...info, bounds: { min: [1, 1, 1], max: [-1, -1, -1] } };
          return [withScene(doc, info, false), withScene(doc, info, true),
                  withScene({ size: 8 }, empty, false), doc];
        }"""
    )
    dropped, kept, bare, original = got
    assert dropped == {
        "size": 8,
        "position": [1, 2, 6.36396],  # 0 + 1.5 * |(1, 1, 4)|
        "scene": {"ambient": [1, 1, 1], "gltf": {"id": "b" * 64, "lights": False}},
    }
    assert kept["scene"]["objects"] == [{"type": "sphere"}]
    assert bare == {"size": 8, "scene": {"gltf": "b" * 64}}
    assert original["scene"]["gltf"]["id"] == "a" * 64  # the editor's object is not changed
