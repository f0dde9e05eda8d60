"""Where the real glTF samples are (`<repo>/../shared/gltf`, read-only) and how to load one.

The one place that names the path: every glTF test imports it from here."""

from __future__ import annotations

import os
from pathlib import Path

from tests.setup_steps import need_dir

# CUBEPROBE_GLTF_SAMPLES may point elsewhere; the default is the project's convention.
SAMPLES = Path(
    os.environ.get(
        "CUBEPROBE_GLTF_SAMPLES", Path(__file__).resolve().parents[2] / ".." / "shared" / "gltf"
    )
)


SET_UP = "the Khronos glTF samples belong in ../shared/gltf (or set CUBEPROBE_GLTF_SAMPLES)"


def samples_dir() -> Path:
    """SAMPLES, or a failure naming the set-up step when it is not there (never a skip)."""
    return need_dir(SAMPLES, SET_UP)


def sample_file(name: str) -> Path:
    """The .glb or .gltf in the sample's folder (e.g. "Duck-Draco")."""
    folder = samples_dir() / name
    files = sorted([*folder.glob("*.glb"), *folder.glob("*.gltf")])
    if not files:
        raise FileNotFoundError(f"no .glb or .gltf in {folder}")
    return files[0]


def sample(name: str) -> tuple[bytes, Path]:
    """The sample's bytes and its folder (for `resolve` of a .gltf's relative URIs)."""
    path = sample_file(name)
    return path.read_bytes(), path.parent
