"""Where the real glTF samples are (`<repo>/../shared/gltf`, read-only) and how to load one.

The one place that names the path: every glTF test imports it from here."""

from __future__ import annotations

import os
from pathlib import Path

# CUBEPROBE_GLTF_SAMPLES may point elsewhere; the default is the project's convention.
SAMPLES = Path(
    os.environ.get(
        "CUBEPROBE_GLTF_SAMPLES", Path(__file__).resolve().parents[2] / ".." / "shared" / "gltf"
    )
)


def sample_file(name: str) -> Path:
    """The .glb or .gltf in the sample's folder (e.g. "Duck-Draco")."""
    folder = SAMPLES / name
    files = sorted([*folder.glob("*.glb"), *folder.glob("*.gltf")])
    if not files:
        raise FileNotFoundError(f"no .glb or .gltf in {folder}")
    return files[0]


def sample(name: str) -> tuple[bytes, Path]:
    """The sample's bytes and its folder (for `resolve` of a .gltf's relative URIs)."""
    path = sample_file(name)
    return path.read_bytes(), path.parent
