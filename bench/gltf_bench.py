"""glTF scenes (issue 9): DamagedHelmet instanced on an 8 x 8 grid (~1M textured triangles),
the probe in the middle of the grid at N = 256.

- validate: `inspect_gltf` over the whole file (what POST /scenes does before it answers);
- first probe: a cold renderer cache, i.e. import + GPU upload + render (`render_ms`), and
  the import + upload part of it (`upload_ms`);
- warm probe: the same scene again (cache hit): its render only;
- over HTTP (gltf_http.py): `cubeprobe serve` with one worker, POST /scenes, then the first
  probe right after the answer and warm probes, with the upload warm-up off and on; with it
  on, also how long the worker takes to hold a second upload, and that file's first probe;
- pyrender: a separate process loads the same GLB with trimesh and renders the six faces
  with pyrender (PYOPENGL_PLATFORM=egl), timed whole (load + six renders) and render only.

Goals: warm >= 5x faster than the pyrender script; first <= 2 x warm + upload.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from bench.gltf_http import over_http
from renderer.gltf import inspect_gltf
from renderer.pipeline import render_request
from renderer.render.face_render import get_renderer
from renderer.validate import validate_request

HELMET = Path(__file__).resolve().parents[1] / ".." / "shared" / "gltf" / "DamagedHelmet"
GRID, SPACING, N = 8, 2.5, 256


def _glb_parts(data: bytes) -> tuple[dict[str, Any], bytes]:
    (json_len,) = struct.unpack("<I", data[12:16])
    doc = json.loads(data[20 : 20 + json_len])
    rest = data[20 + json_len :]
    (bin_len,) = struct.unpack("<I", rest[:4])
    return doc, rest[8 : 8 + bin_len]


def grid_glb(grid: int = GRID, spacing: float = SPACING) -> bytes:
    """DamagedHelmet's GLB with its one node repeated on a grid x grid in the XZ plane
    (the same mesh, so the file stays small: instancing)."""
    doc, body = _glb_parts((HELMET / "DamagedHelmet.glb").read_bytes())
    node = doc["nodes"][0]
    half = (grid - 1) / 2
    doc["nodes"] = [
        {**node, "translation": [(i - half) * spacing, 0.0, (j - half) * spacing]}
        for j in range(grid)
        for i in range(grid)
    ]
    doc["scenes"] = [{"nodes": list(range(grid * grid))}]
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    body += b"\0" * (-len(body) % 4)
    chunks = (
        struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(body), 0x004E4942)
    )
    chunks += body
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


class _Bytes:
    def __init__(self, data: bytes) -> None:
        self.data = data

    def read(self, scene_id: str) -> bytes:
        return self.data


def _request(scene_id: str) -> Any:
    return validate_request(
        {
            "size": N,
            "position": [0.0, 0.3, 0.0],
            "scene": {
                "gltf": scene_id,
                "background": {"type": "color", "color": [0.4, 0.5, 0.7]},
                "ambient": [0.2, 0.2, 0.2],
                "lights": [{"type": "directional", "direction": [-0.3, -1.0, -0.2]}],
            },
        }
    )


PYRENDER_SCRIPT = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np, pyrender, trimesh
mesh = trimesh.load(sys.argv[1])
scene = pyrender.Scene.from_trimesh_scene(mesh, ambient_light=[0.2, 0.2, 0.2])
scene.add(pyrender.DirectionalLight(intensity=3.0), pose=np.eye(4))
n = int(sys.argv[2])
renderer = pyrender.OffscreenRenderer(n, n)
camera = pyrender.PerspectiveCamera(yfov=np.pi / 2, aspectRatio=1.0, znear=0.05, zfar=1000)
cam = scene.add(camera, pose=np.eye(4))
# The six cube faces: the camera (looking along its -Z) turned to +X, -X, +Y, -Y, +Z, -Z.
angles = [(0, -np.pi / 2, 0), (0, np.pi / 2, 0), (np.pi / 2, 0, 0), (-np.pi / 2, 0, 0),
          (0, np.pi, 0), (0, 0, 0)]
poses = []
for rx, ry, rz in angles:
    pose = trimesh.transformations.euler_matrix(rx, ry, rz)
    pose[:3, 3] = (0.0, 0.3, 0.0)
    poses.append(pose)
def six():
    for pose in poses:
        scene.set_pose(cam, pose)
        renderer.render(scene)
t1 = time.perf_counter()
six()  # first: uploads the meshes and textures, compiles shaders
t2 = time.perf_counter()
best = float("inf")
for _ in range(int(sys.argv[3])):
    t = time.perf_counter()
    six()
    best = min(best, time.perf_counter() - t)
print(json.dumps({"script_ms": (t2 - t0) * 1e3, "load_ms": (t1 - t0) * 1e3,
                  "render_ms": best * 1e3}))
"""


def _pyrender(path: Path, repeat: int, n: int = N) -> dict[str, float] | None:
    env = {**os.environ, "PYOPENGL_PLATFORM": "egl"}
    try:
        out = subprocess.run(
            [sys.executable, "-c", PYRENDER_SCRIPT, str(path), str(n), str(repeat)],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
            check=True,
        )
    except (subprocess.SubprocessError, OSError):
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(quick: bool = False) -> str:
    if not HELMET.is_dir():
        return "(no ../shared/gltf/DamagedHelmet: skipped)"
    repeat = 2 if quick else 5
    data = grid_glb()
    t = time.perf_counter()
    info = inspect_gltf(data)
    validate_ms = (time.perf_counter() - t) * 1e3
    source = _Bytes(data)
    req = _request("0" * 64)
    cache = get_renderer().scenes
    cache.clear()
    render_request(_request("f" * 64), _Bytes(grid_glb(1)))  # compile the programs first
    cache.clear()
    first = render_request(req, source)
    warm = min((render_request(req, source) for _ in range(repeat)), key=lambda r: r.render_ms)
    cache.clear()
    tmp = Path(os.environ.get("TMPDIR", "/tmp")) / f"cubeprobe-gltf-bench-{os.getpid()}.glb"
    tmp.write_bytes(data)
    try:
        pyr = _pyrender(tmp, repeat)
    finally:
        tmp.unlink(missing_ok=True)
    cold_ratio = first.render_ms / (2 * warm.render_ms + first.upload_ms)
    lines = [
        f"DamagedHelmet x {GRID * GRID}: {info.triangles:,} triangles, {len(data) / 1e6:.1f} MB; "
        f"N = {N}, ms",
        f"  validate (inspect_gltf)         {validate_ms:8.1f}",
        f"  first probe (import+upload+render) {first.render_ms:5.1f}   "
        f"of which import + upload {first.upload_ms:.1f}",
        f"  warm probe (render only)        {warm.render_ms:8.1f}   ({warm.scene_cache})",
        f"  first / (2 x warm + upload)     {cold_ratio:8.2f}   goal <= 1",
    ]

    def body(scene_id: str) -> dict[str, Any]:
        return dict(_request(scene_id).model_dump(mode="json"))

    try:
        other = grid_glb(spacing=SPACING * 1.01)  # another file of the same cost
        off, on = (over_http(data, other, body, repeat, warmup=w) for w in (False, True))
    except Exception as exc:  # the service part is optional for this table
        lines.append(f"  over HTTP: not measured ({type(exc).__name__}: {exc})")
    else:
        lines += ["  over HTTP, one worker, ms (client; the answer's render_ms): warm-up off | on"]
        for label, key in (("POST /scenes", "upload_ms"), ("warm probe", "warm_ms")):
            lines.append(f"    {label:34s}{off[key]:9.1f} | {on[key]:9.1f}")
        lines.append(
            f"    {'first probe right after the answer':34s}{off['first_ms']:9.1f} | "
            f"{on['first_ms']:9.1f}   ({off['first_render_ms']:.1f} | {on['first_render_ms']:.1f})"
        )
        rows = {
            "first / (2 x warm + upload)": [
                h["first_ms"] / (2 * h["warm_ms"] + h["upload_ms"]) for h in (off, on)
            ],
            "first over HTTP / in-process": [h["first_ms"] / first.render_ms for h in (off, on)],
            "renders that imported their scene": [h["render_imports"] for h in (off, on)],
        }
        lines += [f"    {k:34s}{a:9.2f} | {b:9.2f}" for k, (a, b) in rows.items()]
        settled = on["settled_ms"] / (2 * on["warm_ms"] + on["upload_ms"])
        lines += [
            "    warm-up on, a second file of the same cost: the worker holds it "
            f"{on['warmed_after_ms']:.1f} after its answer;",
            f"    its first probe sent then {on['settled_ms']:9.1f}   "
            f"({on['settled_render_ms']:.1f})   first / (2 x warm + upload) {settled:.2f}",
        ]
    if pyr is None:
        lines.append("  pyrender: not installed (pip install -e '.[bench]')")
    else:
        lines += [
            f"  pyrender script (load + 6 faces) {pyr['script_ms']:7.1f}   "
            f"-> warm is {pyr['script_ms'] / warm.render_ms:.1f}x faster (goal >= 5x)",
            f"  pyrender 6 faces, render only   {pyr['render_ms']:8.1f}   "
            f"-> warm is {pyr['render_ms'] / warm.render_ms:.1f}x faster",
        ]
    return "\n".join(lines)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
