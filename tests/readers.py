"""Independent readers for our outputs: Pillow for PNG, zipfile + Pillow for `faces`,
ktx-parse under Node for KTX2. Layout slicing here follows the issue's text directly,
not renderer/layouts.py, so a wrong layout cannot be hidden by a matching inverse."""

from __future__ import annotations

import atexit
import base64
import io
import json
import shutil
import subprocess
import tempfile
import threading
import zipfile
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
SERVE = ROOT / "tests" / "js" / "serve.mjs"  # ktx_dump.mjs and gltf_validate.mjs, kept running
# Every face output the service offers; equirect is checked on its own.
FACE_OUTPUTS = [
    {"format": "png", "layout": "cross-horizontal"},
    {"format": "png", "layout": "cross-vertical"},
    {"format": "png", "layout": "strip-horizontal"},
    {"format": "png", "layout": "strip-vertical"},
    {"format": "png", "layout": "faces"},
    {"format": "ktx2"},
    {"format": "ktx2", "supercompression": "zstd"},
    {"format": "ktx2", "pixel": "rgba16f"},
    {"format": "ktx2", "pixel": "rgba16f", "supercompression": "zstd"},
]
FACE_FILES = ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"]
# (row, column) of each face in the horizontal cross: middle row -X +Z +X -Z.
CROSS_H = {0: (1, 2), 1: (1, 0), 2: (0, 1), 3: (2, 1), 4: (1, 1), 5: (1, 3)}
CROSS_V = {0: (1, 2), 1: (1, 0), 2: (0, 1), 3: (2, 1), 4: (1, 1), 5: (3, 1)}


def png_pixels(data: bytes) -> np.ndarray:
    img = Image.open(io.BytesIO(data))
    assert img.format == "PNG" and img.mode == "RGBA", (img.format, img.mode)
    return np.asarray(img)


def faces_from_image(img: np.ndarray, layout: str) -> np.ndarray:
    h, w = img.shape[:2]
    if layout == "cross-horizontal":
        n = w // 4
        assert (w, h) == (4 * n, 3 * n)
        return np.stack(
            [img[r * n : (r + 1) * n, c * n : (c + 1) * n] for r, c in CROSS_H.values()]
        )
    if layout == "cross-vertical":
        n = w // 3
        assert (w, h) == (3 * n, 4 * n)
        tiles = [img[r * n : (r + 1) * n, c * n : (c + 1) * n] for r, c in CROSS_V.values()]
        tiles[5] = tiles[5][::-1, ::-1]  # -Z is stored rotated by 180 degrees
        return np.stack(tiles)
    if layout == "strip-horizontal":
        n = h
        assert w == 6 * n
        return np.stack([img[:, f * n : (f + 1) * n] for f in range(6)])
    if layout == "strip-vertical":
        n = w
        assert h == 6 * n
        return img.reshape(6, n, n, 4)
    raise ValueError(layout)


def empty_cells(img: np.ndarray, layout: str) -> list[np.ndarray]:
    n = img.shape[1] // (4 if layout == "cross-horizontal" else 3)
    rows, cols = (3, 4) if layout == "cross-horizontal" else (4, 3)
    used = set((CROSS_H if layout == "cross-horizontal" else CROSS_V).values())
    return [
        img[r * n : (r + 1) * n, c * n : (c + 1) * n]
        for r in range(rows)
        for c in range(cols)
        if (r, c) not in used
    ]


def faces_from_zip(data: bytes) -> np.ndarray:
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert zf.namelist() == FACE_FILES
        return np.stack([png_pixels(zf.read(name)) for name in FACE_FILES])


class _Node:
    """One long-lived Node process (tests/js/serve.mjs) for this pytest process: a node start
    costs more than most reads. Requests go one at a time, in order."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen[str] | None = None
        self.lock = threading.Lock()

    def ask(self, tool: str, path: str) -> dict:
        with self.lock:
            if self.proc is None or self.proc.poll() is not None:
                self.proc = subprocess.Popen(
                    [self.node(), str(SERVE)], cwd=ROOT, text=True, bufsize=1,
                    stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                )  # fmt: skip
                atexit.register(self.proc.kill)
            assert self.proc.stdin and self.proc.stdout
            self.proc.stdin.write(json.dumps({"tool": tool, "file": path}) + "\n")
            line = self.proc.stdout.readline()
        assert line, f"the Node reader exited ({self.proc.poll()}) reading {path}"
        answer = json.loads(line)
        assert "error" not in answer, f"{tool} failed: {answer.get('error')}"
        return dict(answer["result"])

    @staticmethod
    def node() -> str:
        node = shutil.which("node")
        assert node, "node is required for the tests' readers (make test installs it)"
        return node


_NODE = _Node()


def _node_json(tool: str, package: str, data: bytes, suffix: str) -> dict:
    """What a reader in tests/js answers for `data` written to a temporary file; fails, never
    skips, when Node or the npm package is missing."""
    assert (ROOT / "node_modules" / package).is_dir(), "run `make test-deps` (npm install)"
    with tempfile.NamedTemporaryFile(suffix=suffix) as f:
        f.write(data)
        f.flush()
        return _NODE.ask(tool, f.name)


def ktx_parse(data: bytes) -> dict:
    """ktx-parse's view of a KTX2 file."""
    return _node_json("ktx_dump", "ktx-parse", data, ".ktx2")


def gltf_validator(data: bytes) -> dict:
    """The Khronos glTF-Validator's report on a GLB: {errors, warnings, messages}."""
    return _node_json("gltf_validate", "gltf-validator", data, ".glb")


def levels_from_ktx2(data: bytes) -> list[np.ndarray]:
    info = ktx_parse(data)
    dtype = np.uint8 if info["vkFormat"] == 43 else np.float16
    levels = []
    for level, entry in enumerate(info["levels"]):
        n = max(1, info["pixelWidth"] >> level)
        raw = np.frombuffer(base64.b64decode(entry["data"]), dtype=dtype)
        levels.append(raw.reshape(6, n, n, 4))
    return levels


def levels_from_output(req_format: str, layout: str, data: bytes) -> list[np.ndarray]:
    """Every level as (6, n, n, 4), read back with independent readers."""
    if req_format == "ktx2":
        return levels_from_ktx2(data)
    if layout == "faces":
        return [faces_from_zip(data)]
    return [faces_from_image(png_pixels(data), layout)]
