"""The glTF files the page tests use (real samples, from tests/gltf/samples.py) and how they
are handed to the page as File objects."""

from __future__ import annotations

import base64
from pathlib import Path

from tests.gltf.samples import SAMPLES

ORIENTATION = SAMPLES / "OrientationTest" / "OrientationTest.glb"
TEXCOORD = SAMPLES / "TextureCoordinateTest"
TEXCOORD_FILES = [
    TEXCOORD / "TextureCoordinateTest.gltf",
    TEXCOORD / "TextureCoordinateTest.bin",
    TEXCOORD / "TextureCoordinateTemplate.png",
]

# Builds File objects in the page from [name, base64, type] triples.
MAKE_FILES = """(files) => files.map(([name, b64, type]) => {
  const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
  return new File([bytes], name, { type });
})"""


def triples(paths: list[Path]) -> list[list[str]]:
    return [[p.name, base64.b64encode(p.read_bytes()).decode(), ""] for p in paths]


def data_uri_bytes(uri: str) -> tuple[str, bytes]:
    head, _, payload = uri.partition(",")
    assert head.startswith("data:") and head.endswith(";base64"), head
    return head[5:-7], base64.b64decode(payload)
