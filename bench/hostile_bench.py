"""Hostile bodies: /healthz latency and server memory while 16 clients each send a 30 MiB
mesh request at once, against /healthz on the same idle server (a ratio, as every table here).

The server runs with its default limits (32 MiB per body, 64 MiB of bodies in flight), so
most uploads are refused with 503 + Retry-After and the accepted ones are validated in the
validation processes. Memory is read from /proc: the server process's own peak (VmHWM) and
its resident size after the load, and the peak of the whole process tree (server, render
workers, validation processes) sampled every 20 ms.
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx

from bench.processes import serve
from bench.processes import stop as stop_server

MiB = 1 << 20
CLIENTS = 16
BODY_MIB = 30


def _mesh(n: int) -> bytes:
    positions = [[round(i * 1e-4, 4), float(i % 2), -5.0] for i in range(n)]
    indices = [[i, i + 1, i + 2] for i in range(n - 2)]
    mesh = {"type": "mesh", "positions": positions, "indices": indices}
    return json.dumps({"size": 8, "scene": {"objects": [mesh]}}, separators=(",", ":")).encode()


def mesh_body(target_bytes: int) -> bytes:
    """A valid request whose JSON is about `target_bytes`: one long triangle strip."""
    n, body = 10_000, b""
    for _ in range(3):  # bytes per vertex grow with the index digits: refine the count
        body = _mesh(n)
        n = max(3, int(n * target_bytes / len(body)))
    return _mesh(n)


def _kib(pid: int, field: str) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def _tree(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in (
            Path(f"/proc/{p}/task").glob("*/children") if Path(f"/proc/{p}").exists() else []
        ):
            try:
                todo += [int(c) for c in task.read_text().split()]
            except OSError:
                pass
    return out


def _healthz(url: str, stop: threading.Event, out: list[float]) -> None:
    with httpx.Client(base_url=url, timeout=30) as http:
        while not stop.is_set():
            t = time.perf_counter()
            http.get("/healthz")
            out.append((time.perf_counter() - t) * 1e3)
            time.sleep(0.02)


def _p(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def run(quick: bool = False) -> str:
    body = mesh_body(BODY_MIB * MiB)
    with tempfile.TemporaryDirectory(prefix="cubeprobe-hostile-bench-") as tmp:
        proc, url = serve(Path(tmp))
        try:
            idle: list[float] = []
            stop = threading.Event()
            watcher = threading.Thread(target=_healthz, args=(url, stop, idle))
            watcher.start()
            time.sleep(1.0 if quick else 3.0)
            stop.set()
            watcher.join()

            loaded: list[float] = []
            tree_peak = 0
            stop = threading.Event()
            watcher = threading.Thread(target=_healthz, args=(url, stop, loaded))
            watcher.start()

            def post(_: int) -> str:
                try:
                    r = httpx.post(
                        f"{url}/cubemap", content=body, timeout=300,
                        headers={"Content-Type": "application/json"},
                    )  # fmt: skip
                    return str(r.status_code)
                except httpx.HTTPError as exc:
                    return type(exc).__name__

            started = time.perf_counter()
            with ThreadPoolExecutor(CLIENTS) as pool:
                pending = [pool.submit(post, i) for i in range(CLIENTS)]
                while not all(f.done() for f in pending):
                    rss = sum(_kib(p, "VmRSS") for p in _tree(proc.pid))
                    tree_peak = max(tree_peak, rss)
                    time.sleep(0.02)
                codes = Counter(f.result() for f in pending)
            elapsed = time.perf_counter() - started
            time.sleep(1.0)
            stop.set()
            watcher.join()
            time.sleep(2.0)  # let the validation processes finish and the allocator settle
            server_peak = _kib(proc.pid, "VmHWM")
            server_after = _kib(proc.pid, "VmRSS")
            tree_after = sum(_kib(p, "VmRSS") for p in _tree(proc.pid))
        finally:
            stop_server(proc)
    p99_idle, p99_load = _p(idle, 0.99), _p(loaded, 0.99)
    answers = ", ".join(f"{n} x {c}" for c, n in sorted(codes.items()))
    lines = [
        f"{CLIENTS} clients x {len(body) / MiB:.1f} MiB mesh request at once (default limits: "
        f"32 MiB per body, 64 MiB in flight), 1 render worker; took {elapsed:.1f} s",
        f"answers: {answers}",
        "",
        f"{'GET /healthz, ms':<26} {'p50':>7} {'p99':>7} {'max':>7} {'n':>5}",
        f"{'idle':<26} {statistics.median(idle):>7.1f} {p99_idle:>7.1f} {max(idle):>7.1f} "
        f"{len(idle):>5}",
        f"{'under the uploads':<26} {statistics.median(loaded):>7.1f} {p99_load:>7.1f} "
        f"{max(loaded):>7.1f} {len(loaded):>5}",
        f"p99 under load / idle p99: {p99_load / max(p99_idle, 1e-3):.1f}x "
        f"(goal: p99 under 100 ms)",
        "",
        f"server process RSS: peak {server_peak / 1024:.0f} MiB, "
        f"after {server_after / 1024:.0f} MiB",
        f"whole process tree RSS: peak {tree_peak / 1024:.0f} MiB (sampled), "
        f"after {tree_after / 1024:.0f} MiB",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
