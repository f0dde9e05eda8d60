"""Costly scenes: small uploads that cost a worker much (many primitives, a deep node chain
with a mesh on every node, textures that decode to gigabytes). Each is uploaded and probed at
N=16 on a server with the default limits and on one with the limits of issue 23 lifted (the
"before"), in the same run: upload status and seconds, probe status and seconds, and the peak
resident memory of the whole process tree (server, render worker, validators), sampled every
20 ms."""

from __future__ import annotations

import io
import json
import struct
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from PIL import Image

from bench.hostile_bench import _kib, _tree
from bench.processes import serve
from bench.processes import stop as stop_server

MiB = 1 << 20
# The limits of issue 23, lifted far enough that each file is accepted: the "before".
LIFTED = {
    "CUBEPROBE_MAX_DRAW_ITEMS": "10000000",
    "CUBEPROBE_MAX_NODES": "10000000",
    "CUBEPROBE_MAX_TOTAL_TEXTURE_PIXELS": str(4 * 8192 * 8192),
}


def _glb(doc: dict[str, Any], body: bytes) -> bytes:
    body += b"\0" * (-len(body) % 4)
    doc["buffers"] = [{"byteLength": len(body)}]
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    chunks = struct.pack("<II", len(js), 0x4E4F534A) + js
    chunks += struct.pack("<II", len(body), 0x004E4942) + body
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def _triangles(n: int) -> tuple[bytes, list[dict[str, Any]], list[dict[str, Any]]]:
    """n separate triangles in front of the probe: (buffer, views, accessors) of POSITION."""
    t = np.arange(n, dtype=np.float32)
    tri = np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], np.float32)
    pos = tri[None] + np.stack([t * 0.01 - n * 0.005, t * 0, t * 0 - 3], 1)[:, None]
    data = pos.astype(np.float32).tobytes()
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": len(data)}]
    flat = pos.reshape(-1, 3)
    acc = [
        {
            "bufferView": 0, "componentType": 5126, "count": 3 * n, "type": "VEC3",
            "min": flat.min(0).tolist(), "max": flat.max(0).tolist(),
        }
    ]  # fmt: skip
    return data, views, acc


def many_primitives(primitives: int = 150_000, per: int = 12) -> bytes:
    data, views, acc = _triangles(per)
    prims = [{"attributes": {"POSITION": 0}} for _ in range(primitives)]
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}], "meshes": [{"primitives": prims}],
        "accessors": acc, "bufferViews": views,
    }  # fmt: skip
    return _glb(doc, data)


def deep_chain(depth: int = 100_000) -> bytes:
    data, views, acc = _triangles(2)
    nodes: list[dict[str, Any]] = [
        {"mesh": 0, **({"children": [i + 1]} if i + 1 < depth else {})} for i in range(depth)
    ]
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": acc, "bufferViews": views,
    }  # fmt: skip
    return _glb(doc, data)


def zero_textures(count: int = 4, edge: int = 8192) -> bytes:
    buf = io.BytesIO()
    Image.new("1", (edge, edge)).save(buf, "PNG", optimize=True)
    png = buf.getvalue()
    data, views, acc = _triangles(2)
    uv = np.zeros((6, 2), np.float32).tobytes()
    body = data + uv
    views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(uv)})
    acc.append({"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC2"})
    images = []
    for _ in range(count):
        pad = b"\0" * (-len(body) % 4)
        body += pad
        views.append({"buffer": 0, "byteOffset": len(body), "byteLength": len(png)})
        images.append({"bufferView": len(views) - 1, "mimeType": "image/png"})
        body += png
    textures = [{"source": i} for i in range(count)]
    mats = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": i}}} for i in range(count)]
    prims = [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": i} for i in range(count)]
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}], "meshes": [{"primitives": prims}], "accessors": acc,
        "bufferViews": views, "images": images, "textures": textures, "materials": mats,
    }  # fmt: skip
    return _glb(doc, body)


CASES: list[tuple[str, Callable[[], bytes]]] = [
    ("150,000 primitives, 1.8M triangles", many_primitives),
    ("100,000-deep chain, a mesh on every node", deep_chain),
    ("four 8192x8192 zero PNGs", zero_textures),
    # Just inside the default limits: what is accepted must render within them.
    ("10,000 primitives, 120,000 triangles", lambda: many_primitives(10_000)),
    ("10,000-deep chain, a mesh on every node", lambda: deep_chain(10_000)),
    ("four 4096x4096 zero PNGs", lambda: zero_textures(4, 4096)),
]


def _measure(url: str, pid: int, data: bytes) -> dict[str, Any]:
    peak = 0
    done = threading.Event()

    def sample() -> None:
        nonlocal peak
        while not done.is_set():
            peak = max(peak, sum(_kib(p, "VmRSS") for p in _tree(pid)))
            time.sleep(0.02)

    watcher = threading.Thread(target=sample)
    watcher.start()
    out: dict[str, Any] = {}
    try:
        with httpx.Client(base_url=url, timeout=600) as http:
            t = time.perf_counter()
            up = http.post("/scenes", content=data, headers={"Content-Type": "model/gltf-binary"})
            out["upload"] = (up.status_code, time.perf_counter() - t)
            if up.status_code in (200, 201):
                req = {"size": 16, "scene": {"gltf": up.json()["id"]}}
                t = time.perf_counter()
                probe = http.post("/cubemap", json=req)
                out["probe"] = (probe.status_code, time.perf_counter() - t)
            else:
                out["field"] = up.json().get("errors", [{}])[0].get("field")
    finally:
        done.set()
        watcher.join()
    out["peak_mib"] = peak / 1024
    return out


def _server(tmp: str, extra: dict[str, str]) -> tuple[subprocess.Popen[bytes], str]:
    return serve(
        Path(tmp), CUBEPROBE_SCENE_WARMUP="false", CUBEPROBE_RENDER_DEADLINE_S="300", **extra
    )


def _cell(result: dict[str, Any]) -> str:
    status, seconds = result["upload"]
    text = f"upload {status} {seconds:.1f} s"
    if "probe" in result:
        text += f", probe {result['probe'][0]} {result['probe'][1]:.1f} s"
    else:
        text += f" ({result.get('field')})"
    return text + f", tree peak {result['peak_mib']:.0f} MiB"


def _small(i: int) -> bytes:
    """A different tiny scene each time (i + 2 triangles): never stored already."""
    data, views, acc = _triangles(i + 2)
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": acc, "bufferViews": views,
    }  # fmt: skip
    return _glb(doc, data)


def _timed_upload(url: str, data: bytes, took: list[float]) -> None:
    t = time.perf_counter()
    httpx.post(
        f"{url}/scenes", content=data, headers={"Content-Type": "model/gltf-binary"}, timeout=600
    )
    took.append(time.perf_counter() - t)


def validators(repeats: int = 2) -> str:
    """CUBEPROBE_SCENE_VALIDATE_PROCESSES 1 and 2, interleaved: three small uploads sent
    while a 10,000-primitive one validates; the idle tree's memory."""
    glb = {"Content-Type": "model/gltf-binary"}
    slow = many_primitives(10_000)
    rows = [
        "| processes | small uploads beside a slow one (s) | the slow one (s) | idle tree |",
        "|---|---|---|---|",
    ]
    for rep in range(repeats):
        for procs in ("1", "2"):
            with tempfile.TemporaryDirectory(prefix="cubeprobe-validators-") as tmp:
                proc, url = _server(tmp, {"CUBEPROBE_SCENE_VALIDATE_PROCESSES": procs})
                try:
                    time.sleep(3.0)  # every validator started and warm
                    idle = sum(_kib(p, "VmRSS") for p in _tree(proc.pid)) / 1024
                    took: list[float] = []

                    thread = threading.Thread(target=_timed_upload, args=(url, slow, took))
                    thread.start()
                    time.sleep(0.5)  # the slow one is being validated
                    small = []
                    for i in range(3):
                        t = time.perf_counter()
                        r = httpx.post(
                            f"{url}/scenes", content=_small(10 * rep + i), headers=glb, timeout=120
                        )
                        assert r.status_code == 201, r.text
                        small.append(f"{time.perf_counter() - t:.2f}")
                    thread.join()
                finally:
                    stop_server(proc)
            rows.append(f"| {procs} | {', '.join(small)} | {took[0]:.1f} | {idle:.0f} MiB |")
    return "\n".join(rows)


def run(quick: bool = False) -> str:
    return costs() + "\n\n" + validators(1 if quick else 2)


def costs() -> str:
    rows = [
        "| file | GLB bytes | limits lifted (before) | default limits (after) |",
        "|---|---|---|---|",
    ]
    for name, make in CASES:
        data = make()
        cells = []
        for extra in (LIFTED, {}):
            with tempfile.TemporaryDirectory(prefix="cubeprobe-costly-") as tmp:
                proc, url = _server(tmp, extra)
                try:
                    time.sleep(2.0)  # the validator and worker finish starting
                    cells.append(_cell(_measure(url, proc.pid, data)))
                finally:
                    stop_server(proc)
        rows.append(f"| {name} | {len(data)} | {cells[0]} | {cells[1]} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(run())
