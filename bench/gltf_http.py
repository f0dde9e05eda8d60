"""The glTF table's service part (gltf_bench.py): `cubeprobe serve` with one worker, with
the upload warm-up (README, "Workers") off and on, so the table shows both in one run."""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
from prometheus_client.parser import text_string_to_metric_families

from bench.processes import free_port, process

GLB = {"Content-Type": "model/gltf-binary"}
ROOT = Path(__file__).resolve().parents[1]


def _metric(url: str, name: str, **labels: str) -> float:
    text = httpx.get(f"{url}/metrics", timeout=10).text
    return sum(
        s.value
        for family in text_string_to_metric_families(text)
        for s in family.samples
        if s.name == name and all(s.labels.get(k) == v for k, v in labels.items())
    )


def _outcomes(url: str) -> dict[str, float]:
    text = httpx.get(f"{url}/metrics", timeout=10).text
    return {
        s.labels["outcome"]: s.value
        for family in text_string_to_metric_families(text)
        for s in family.samples
        if s.name == "cubeprobe_scene_warmups_total" and s.value
    }


def _upload(url: str, data: bytes) -> tuple[str, float]:
    t = time.perf_counter()
    answer = httpx.post(f"{url}/scenes", content=data, headers=GLB, timeout=600)
    answer.raise_for_status()
    return str(answer.json()["id"]), (time.perf_counter() - t) * 1e3


def _probe(url: str, body: dict[str, Any], dy: float) -> tuple[float, float]:
    """(client ms, the answer's render_ms) of one probe at a new position (no cache hit)."""
    body = {**body, "position": [0.0, 0.3 + dy, 0.0]}
    t = time.perf_counter()
    r = httpx.post(f"{url}/cubemap", json=body, headers={"Accept": "application/json"}, timeout=600)
    r.raise_for_status()
    return (time.perf_counter() - t) * 1e3, float(r.json()["render_ms"])


def over_http(
    data: bytes, other: bytes, body_for: Any, warm_repeat: int, warmup: bool
) -> dict[str, float]:
    """POST /scenes (stream, hash, validate, store), the first probe sent right after the
    answer, and warm probes. With the warm-up on, also a second file (`other`, the same size):
    how long after its answer the worker holds it, and its first probe sent then."""
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="cubeprobe-gltf-bench-") as tmp_s:
        tmp = Path(tmp_s)
        port = free_port()
        env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
        env |= {
            "CUBEPROBE_PORT": str(port),
            "CUBEPROBE_WORKERS": "1",
            "CUBEPROBE_DATA_DIR": str(tmp / "data"),
            "CUBEPROBE_LOG_LEVEL": "warning",
            "CUBEPROBE_SCENE_WARMUP": "true" if warmup else "false",
            # The server runs this tree, not whichever one the venv's `cubeprobe` points at.
            "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])]),
        }
        url = f"http://127.0.0.1:{port}"
        cli = str(Path(sys.executable).parent / "cubeprobe")
        with process([cli, "serve"], env, f"{url}/readyz", tmp / "service.log"):
            scene_id, out["upload_ms"] = _upload(url, data)
            body = body_for(scene_id)
            out["first_ms"], out["first_render_ms"] = _probe(url, body, 0.0)
            warm = [_probe(url, body, 0.01 * (i + 1)) for i in range(warm_repeat)]
            out["warm_ms"], out["warm_render_ms"] = min(warm)
            out["render_imports"] = _metric(url, "cubeprobe_scene_render_imports_total")
            if warmup:
                other_id, _ = _upload(url, other)
                t = time.perf_counter()
                while _metric(url, "cubeprobe_scene_warmups_total", outcome="imported") < 2:
                    if time.perf_counter() - t > 300:
                        raise RuntimeError(f"no warm-up of the second file: {_outcomes(url)}")
                    time.sleep(0.05)
                out["warmed_after_ms"] = (time.perf_counter() - t) * 1e3
                out["settled_ms"], out["settled_render_ms"] = _probe(url, body_for(other_id), 0)
    return out
