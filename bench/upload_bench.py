"""Issue 20, faster uploads: what a glTF upload costs against trimesh's load of the same
file (DamagedHelmet on the 8 x 8 grid of gltf_bench.py, ~1M triangles, five 2048^2
textures), best of a few runs each, in turns.

- validate: `inspect_gltf` (what POST /scenes does before it answers: every image decoded);
- import: `import_gltf` (what a worker does on a scene's first probe), then the GPU upload;
- trimesh.load: the same bytes as a trimesh Scene (one mesh and 64 transforms; its
  textures are opened, not decoded); and with its five textures decoded to RGBA as well.

Goal: upload (validate + import) <= 2x trimesh's load.
"""

from __future__ import annotations

import io
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bench.gltf_bench import HELMET, grid_glb
from renderer.gltf import import_gltf, inspect_gltf
from renderer.render.face_render import get_renderer
from renderer.render.gltf_scene import upload

GOAL = 2.0
TEXTURES = (
    "baseColorTexture",
    "metallicRoughnessTexture",
    "normalTexture",
    "occlusionTexture",
    "emissiveTexture",
)


def _best(fns: dict[str, Callable[[], Any]], repeat: int) -> dict[str, float]:
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(repeat):
        for name, fn in fns.items():
            t = time.perf_counter()
            fn()
            best[name] = min(best[name], (time.perf_counter() - t) * 1e3)
    return best


def run(quick: bool = False) -> str:
    if not HELMET.is_dir():
        return "(no ../shared/gltf/DamagedHelmet: skipped)"
    try:
        import trimesh
    except ImportError:
        return "trimesh: not installed (make bench-deps)"
    data = grid_glb()
    ctx = get_renderer().ctx

    def scene() -> Any:
        return trimesh.load(io.BytesIO(data), file_type="glb")

    def with_textures() -> None:
        for geometry in scene().geometry.values():
            material = geometry.visual.material
            for name in TEXTURES:
                image = getattr(material, name, None)
                if image is not None:
                    np.asarray(image.convert("RGBA"))

    def gpu() -> None:
        upload(ctx, import_gltf(data)).release()

    fns = {
        "validate": lambda: inspect_gltf(data),
        "import": lambda: import_gltf(data),
        "import + GPU upload": gpu,
        "trimesh.load": scene,
        "trimesh.load + textures": with_textures,
    }
    best = _best(fns, 2 if quick else 4)
    ours = best["validate"] + best["import"]
    lines = [f"DamagedHelmet x 64 ({len(data) / 1e6:.1f} MB), ms, best of runs in turns"]
    lines += [f"  {name:34s}{ms:9.1f}" for name, ms in best.items()]
    for peer in ("trimesh.load", "trimesh.load + textures"):
        ratio = ours / best[peer]
        met = "met" if ratio <= GOAL else "NOT met"
        lines.append(
            f"  upload (validate + import) / {peer:24s}{ratio:7.2f}   goal <= {GOAL} ({met})"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
