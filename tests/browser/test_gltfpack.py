"""gltfpack.js in Chromium, without the service: what the upload panel sends for a set of files
(a .glb as it is; a .gltf with its .bin and images made self-contained with data: URIs), and
the files it refuses before anything is sent."""

from __future__ import annotations

import base64
import hashlib
import json
from pathlib import Path
from typing import Any

import pytest

from .conftest import PreviewPage
from .gltf_files import MAKE_FILES, ORIENTATION, SAMPLES, TEXCOORD_FILES, data_uri_bytes, triples


def _pack(p: PreviewPage, paths: list[Path]) -> dict[str, Any]:
    """gltfpack.packScene on these files, in the page: the body as text, or the error."""
    return dict(
        p.page.evaluate(
            f"""async (files) => {{
              const m = await import('/static/js/gltfpack.js');
              const entries = ({MAKE_FILES})(files).map((file) => ({{ file, path: file.name }}));
              try {{
                const r = await m.packScene(entries);
                const bytes = new Uint8Array(await r.body.arrayBuffer());
                let b64 = '';
                for (let i = 0; i < bytes.length; i += 0x8000) {{
                  b64 += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
                }}
                return {{ type: r.type, name: r.name, packed: r.packed, unused: r.unused,
                          text: r.type === m.GLTF_TYPE ? await r.body.text() : null,
                          base64: btoa(b64), size: r.body.size }};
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
    assert "buffers[0].uri: TextureCoordinateTest.bin" in missing["error"]
    # Nothing that is a scene; two scenes at once.
    assert "No .glb or .gltf" in _pack(preview, [TEXCOORD_FILES[1]])["error"]
    assert "One scene at a time" in _pack(preview, [ORIENTATION, TEXCOORD_FILES[0]])["error"]


@pytest.mark.parametrize(
    "folder", ["TextureCoordinateTest", "TextureTransformTest", "Duck-Draco", "LightsPunctualLamp"]
)
def test_pack_gives_the_bytes_and_id_of_the_cli(preview: PreviewPage, folder: str) -> None:
    """A .gltf dropped with its files becomes exactly what `cubeprobe render x.gltf` packs, so
    the page and the CLI store one file under one id (and share its cache keys)."""
    from renderer.scenefile import load_scene_file

    files = sorted(p for p in (SAMPLES / folder).iterdir() if not p.name.startswith("SOURCE-"))
    gltf = next(p for p in files if p.suffix == ".gltf")
    got = _pack(preview, files)
    assert "error" not in got, got
    body = base64.b64decode(got["base64"])
    cli = load_scene_file(gltf)
    assert hashlib.sha256(body).hexdigest() == cli.scene_id
    assert body == cli.data


# Python's json, not the page's code, says what each text must become.
TRICKY = [
    '{"a":1.0,"b":1,"c":-0.0,"d":-0,"e":1e-5,"f":0.0001,"g":1E16,"h":9999999999999998.0}',
    '{"big":123456789012345678901234567890,"neg":-12345678901234567890,"x":[1.5e300,5e-324]}',
    '{"2":"two","1":"one","a":{"10":1,"9":2},"a":{"dup":true}}',
    ' { "s" : "t\\u00e9\\n\\t\\"\\\\\\/\\u0001\\ud83d\\ude00 ü € \u2028" ,'
    ' "e" : [ ] , "o" : { } } ',
    "[NaN,Infinity,-Infinity,true,false,null,0.1,0.30000000000000004,123.456e-7,1e400]",
    '{"uri":"data:application/octet-stream;base64,AAAA","n":[1,2.50,3e0,-4E+2,7e-07]}',
]


def test_pyjson_writes_what_python_json_writes(preview: PreviewPage) -> None:
    got = preview.page.evaluate(
        """async (texts) => {
          const m = await import('/static/js/pyjson.js');
          return texts.map((t) => m.dumps(m.parse(t)));
        }""",
        TRICKY,
    )
    for text, out in zip(TRICKY, got, strict=True):
        assert out == json.dumps(json.loads(text), separators=(",", ":"), ensure_ascii=False), text
    errors = preview.page.evaluate(
        """async (texts) => {
          const m = await import('/static/js/pyjson.js');
          return texts.map((t) => { try { m.parse(t); return null; }
                                    catch (e) { return e instanceof m.PyJsonError; } });
        }""",
        ['{"a":1,}', "[01]", '{"a" 1}', '"x', "[1] 2", '{"a":"\u0001"}', "", "nul"],
    )
    assert errors == [True] * 8
