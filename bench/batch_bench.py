"""Batch throughput: a 64-item batch at N = 128 against the same 64 renders sent as single
POST /cubemap requests by a concurrent client, on one server, in the same run.

Both sides are cache misses: each round gives the batch and the singles their own exposure
(the same work otherwise), and rounds alternate which goes first. Goal: the batch is at
least as fast as the singles. `run(quick)` returns the printed table; `python -m
bench.batch_bench [--quick]` prints it. Everything runs on loopback and stops by itself.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

from app.client import CubeprobeClient
from bench.processes import free_port, process
from renderer.demo import demo_request

BIN = Path(sys.executable).parent
ITEMS = 64
SIZE = 128


@contextmanager
def _server(data_dir: Path, **settings: Any) -> Iterator[str]:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    env.update({f"CUBEPROBE_{k.upper()}": str(v) for k, v in settings.items()})
    env.update(
        CUBEPROBE_PORT=str(port), CUBEPROBE_DATA_DIR=str(data_dir), CUBEPROBE_LOG_LEVEL="warning"
    )
    url = f"http://127.0.0.1:{port}"
    with process([str(BIN / "cubeprobe"), "serve"], env, f"{url}/readyz", data_dir / "server.log"):
        yield url


def _positions() -> list[list[float]]:
    return [[(i % 4) - 1.5, 0.5 + (i // 4 % 4) * 0.5, (i // 16) - 1.5] for i in range(ITEMS)]


def _defaults() -> dict[str, Any]:
    # A fresh exposure: every render of this round is a miss.
    return {"size": SIZE, "exposure": 1.0 + (uuid.uuid4().int % 10**6) / 1e8}


def _batch(url: str, scene: dict[str, Any]) -> float:
    body = {
        "scene": scene,
        "defaults": _defaults(),
        "probes": [{"position": p} for p in _positions()],
    }
    with CubeprobeClient(url) as client:
        started = time.perf_counter()
        created = client.submit_batch(body)
        final = client.wait(created["id"], timeout=600)
        seconds = time.perf_counter() - started
    if final["done"] != ITEMS:
        raise RuntimeError(f"batch ended {final}")
    return seconds


def _singles(url: str, scene: dict[str, Any], clients: int) -> float:
    defaults = _defaults()
    with httpx.Client(base_url=url, timeout=600) as http:

        def one(position: list[float]) -> None:
            r = http.post("/cubemap", json={**defaults, "scene": scene, "position": position})
            if r.status_code != 200 or r.headers.get("x-cache") != "miss":
                raise RuntimeError(f"single render answered {r.status_code}")

        started = time.perf_counter()
        with ThreadPoolExecutor(clients) as pool:
            list(pool.map(one, _positions()))
        return time.perf_counter() - started


def run(quick: bool = False) -> str:
    rounds = 1 if quick else 3
    workers = max(1, len(os.sched_getaffinity(0)))
    clients = 2 * workers  # enough to keep every worker busy, as the batch runner does
    scene = demo_request()["scene"]
    batch_s: list[float] = []
    single_s: list[float] = []
    with tempfile.TemporaryDirectory(prefix="cubeprobe-batch-bench-") as tmp:
        with _server(Path(tmp), workers=workers) as url:
            _singles(url, scene, clients)  # warm-up: workers' first renders, connections
            for r in range(rounds):
                if r % 2 == 0:
                    batch_s.append(_batch(url, scene))
                    single_s.append(_singles(url, scene, clients))
                else:
                    single_s.append(_singles(url, scene, clients))
                    batch_s.append(_batch(url, scene))
    b, s = statistics.median(batch_s), statistics.median(single_s)
    singles = f"POST /cubemap x {ITEMS}, {clients} concurrent clients"
    lines = [
        f"{ITEMS} probes of the demo scene at N = {SIZE}, {workers} workers, "
        f"median of {rounds} round(s), every render a miss",
        "",
        f"{'case':<44} {'seconds':>8} {'probes/s':>9}",
        f"{'POST /batches (submit -> SSE end)':<44} {b:>8.2f} {ITEMS / b:>9.1f}",
        f"{singles:<44} {s:>8.2f} {ITEMS / s:>9.1f}",
        "",
        f"batch / singles throughput: {s / b:.2f}x (goal: >= 1.00)",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python -m bench.batch_bench")
    parser.add_argument("--quick", action="store_true", help="one round instead of three")
    print(run(quick=parser.parse_args().quick))
