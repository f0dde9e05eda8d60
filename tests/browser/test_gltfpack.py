"""gltfpack.js in Chromium, without the service: what the upload panel sends for a set of files
(a .glb as it is; a .gltf with its .bin and images made self-contained with data: URIs), and
the files it refuses before anything is sent."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .conftest import PreviewPage
from .gltf_files import MAKE_FILES, ORIENTATION, TEXCOORD_FILES, data_uri_bytes, triples


def _pack(p: PreviewPage, paths: list[Path]) -> dict[str, Any]:
    """gltfpack.packScene on these files, in the page: the body as text, or the error."""
    return dict(
        p.page.evaluate(
            f"""async (files) => {{
              const m = await import('/static/js/gltfpack.js');
              const entries = ({MAKE_FILES})(files).map((file) => ({{ file, path: file.name }}));
              try {{
                const r = await m.packScene(entries);
                return {{ type: r.type, name: r.name, packed: r.packed, unused: r.unused,
                          text: r.type === m.GLTF_TYPE ? await r.body.text() : null,
                          size: r.body.size }};
              }} catch (e) {{
                return {{ error: e.message, packError: e instanceof m.PackError }};
              }}
            }}""",
            triples(paths),
        )
    )


def test_pack_makes_a_gltf_self_contained(preview: PreviewPage) -> None:
    """In the page, without the service: the .bin and the PNG become data: URIs holding their
    exact bytes and nothing else in the JSON changes; a GLB goes up as it is; a missing file is
    named before anything is sent."""
    original = json.loads(TEXCOORD_FILES[0].read_text())
    got = _pack(preview, TEXCOORD_FILES)
    assert got["type"] == "model/gltf+json" and got["name"] == "TextureCoordinateTest.gltf"
    assert sorted(got["packed"]) == sorted(p.name for p in TEXCOORD_FILES[1:])
    assert got["unused"] == []
    packed = json.loads(got["text"])
    kind, data = data_uri_bytes(packed["buffers"][0]["uri"])
    assert kind == "application/octet-stream" and data == TEXCOORD_FILES[1].read_bytes()
    for image in packed["images"]:
        kind, data = data_uri_bytes(image["uri"])
        assert kind == "image/png" and data == TEXCOORD_FILES[2].read_bytes()
    for part in (packed, original):
        for item in part["buffers"] + part["images"]:
            item.pop("uri")
    assert packed == original
    # A GLB: as it is; an extra file is reported unused.
    glb = _pack(preview, [ORIENTATION, TEXCOORD_FILES[2]])
    assert glb["type"] == "model/gltf-binary" and glb["size"] == ORIENTATION.stat().st_size
    assert glb["unused"] == [TEXCOORD_FILES[2].name]
    # The .gltf without its .bin: named, with the file it needs.
    missing = _pack(preview, [TEXCOORD_FILES[0], TEXCOORD_FILES[2]])
    assert missing["packError"], missing
    assert "buffers[0]: TextureCoordinateTest.bin" in missing["error"]
    # Nothing that is a scene; two scenes at once.
    assert "No .glb or .gltf" in _pack(preview, [TEXCOORD_FILES[1]])["error"]
    assert "One scene at a time" in _pack(preview, [ORIENTATION, TEXCOORD_FILES[0]])["error"]
