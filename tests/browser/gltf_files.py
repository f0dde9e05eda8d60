"""The glTF files the page tests use (real samples from <repo>/../shared/gltf) and how they
are handed to the page as File objects."""

from __future__ import annotations

import base64
import subprocess
from pathlib import Path


def _samples() -> Path:
    """<repo>/../shared/gltf; in a git worktree, beside the main checkout instead."""
    root = Path(__file__).resolve().parents[2]
    here = root / ".." / "shared" / "gltf"
    if here.is_dir():
        return here
    common = subprocess.run(
        ["git", "rev-parse", "--path-format=absolute", "--git-common-dir"],
        cwd=root,
        capture_output=True,
        text=True,
    ).stdout.strip()
    return Path(common).parent / ".." / "shared" / "gltf" if common else here


SAMPLES = _samples()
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
