"""What it must show, 4: faults. A worker killed mid-render fails only its request; a corrupt or
truncated cache entry is re-rendered, never served; an unusable cache directory still serves;
a render past its deadline answers 504 and its worker is replaced; workers are recycled."""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import AbstractContextManager
from pathlib import Path

import httpx

from renderer.demo import demo_request
from tests.waiting import wait_until

from .conftest import LiveServer, unique_request

StartServer = Callable[..., AbstractContextManager[LiveServer]]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _wait_for(predicate: Callable[[], bool], timeout: float, what: str) -> None:
    wait_until(predicate, timeout, what)


def _worker(server: LiveServer) -> dict:
    return server.readyz()["workers"][0]


# Renders of 2048 texels sleep 60 s in the worker first (the test render delay), so "busy"
# means "still rendering" for as long as the test needs, on any machine; smaller renders in
# the same test are not delayed.
SLOW = {"test_render_delay_s": 60, "test_render_delay_min_size": 2048}


def test_kill_9_fails_only_that_request(start_server: StartServer) -> None:
    with start_server(workers=1, **SLOW) as server:
        victim = _worker(server)["pid"]
        big = {**demo_request(), "size": 2048}
        with ThreadPoolExecutor(1) as pool:
            pending = pool.submit(httpx.post, f"{server.url}/cubemap", json=big, timeout=60)
            _wait_for(lambda: _worker(server)["state"] == "busy", 20, "the render to start")
            os.kill(victim, signal.SIGKILL)  # within its 60 s delay: mid-render for certain
            killed = pending.result(timeout=60)
        assert killed.status_code == 503, killed.text
        assert killed.headers["content-type"] == "application/problem+json"
        assert killed.json()["type"].endswith("worker-crashed")
        assert "died during a render (killed by signal SIGKILL)" in server.log()
        assert "retry-after" in killed.headers
        after = httpx.post(f"{server.url}/cubemap", json=unique_request(), timeout=60)
        assert after.status_code == 200 and after.content.startswith(PNG_MAGIC)
        assert _worker(server)["pid"] != victim
        assert server.metric("cubeprobe_worker_restarts_total", reason="crashed") == 1
        assert server.metric("cubeprobe_renders_total", outcome="crashed") == 1
        # The failure was not cached: the same request now renders.
        again = httpx.post(f"{server.url}/cubemap", json={**big, "size": 64}, timeout=60)
        assert again.status_code == 200


def _entry_path(server: LiveServer, key: str) -> Path:
    return server.data_dir / "cache" / "objects" / key[:2] / key


def test_corrupt_and_truncated_entries_are_rerendered(start_server: StartServer) -> None:
    # memory_cache_bytes=0: every hit comes from disk, so disk damage shows.
    with start_server(workers=1, memory_cache_bytes=0) as server, server.client() as http:
        req = unique_request(size=64)
        first = http.post("/cubemap", json=req)
        key = first.headers["etag"].strip('"')
        path = _entry_path(server, key)
        assert path.is_file()
        assert http.post("/cubemap", json=req).headers["x-cache"] == "hit"

        blob = bytearray(path.read_bytes())
        blob[len(blob) // 2] ^= 0xFF  # one flipped byte, length unchanged
        path.write_bytes(bytes(blob))
        rerendered = http.post("/cubemap", json=req)
        assert rerendered.status_code == 200
        assert rerendered.headers["x-cache"] == "miss"
        assert rerendered.content == first.content
        assert server.metric("cubeprobe_cache_corrupt_total", tier="disk") == 1
        assert http.get(first.headers["location"]).content == first.content

        path.write_bytes(path.read_bytes()[:1000])  # truncated
        gone = http.get(first.headers["location"])
        assert gone.status_code == 404, "a truncated entry must never be served"
        assert server.metric("cubeprobe_cache_corrupt_total", tier="disk") == 2
        again = http.post("/cubemap", json=req)
        assert again.headers["x-cache"] == "miss" and again.content == first.content
        assert server.renders() == 3


def test_unusable_cache_directory_still_serves(start_server: StartServer, tmp_path: Path) -> None:
    # Tests may run as root, for whom chmod does not make a directory read-only; a cache
    # directory below a regular file cannot be created by anyone.
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("x")
    with start_server(workers=1, data_dir=blocker / "data", memory_cache_bytes=0) as server:
        with server.client() as http:
            req = unique_request()
            one, two = http.post("/cubemap", json=req), http.post("/cubemap", json=req)
        assert one.status_code == two.status_code == 200
        assert one.content == two.content and one.content.startswith(PNG_MAGIC)
        assert two.headers["x-cache"] == "miss"  # nothing could be stored
        assert server.metric("cubeprobe_cache_errors_total", tier="disk") >= 1
        assert server.readyz()["status"] == "ready"


def test_deadline_answers_504_and_replaces_the_worker(start_server: StartServer) -> None:
    # The 2048 render sleeps 60 s, far past the deadline; the quick one after it is not
    # delayed and has the whole 5 s (a new worker's first render, on a loaded machine).
    with start_server(workers=1, render_deadline_s=5, **SLOW) as server:
        victim = _worker(server)["pid"]
        slow = httpx.post(
            f"{server.url}/cubemap", json={**demo_request(), "size": 2048}, timeout=60
        )
        assert slow.status_code == 504, slow.text
        assert slow.json()["type"].endswith("render-timeout")
        assert server.metric("cubeprobe_worker_restarts_total", reason="deadline") == 1
        quick = httpx.post(f"{server.url}/cubemap", json=unique_request(size=16), timeout=60)
        assert quick.status_code == 200
        assert _worker(server)["pid"] != victim


def test_workers_are_recycled_after_n_renders(start_server: StartServer) -> None:
    with start_server(workers=1, recycle_after=2) as server, server.client() as http:
        pids = []
        for _ in range(5):
            pids.append(_worker(server)["pid"])
            assert http.post("/cubemap", json=unique_request(size=8)).status_code == 200
            _wait_for(lambda: _worker(server)["state"] == "ready", 30, "the worker")
        assert len(set(pids)) == 3  # renders 1-2, 3-4, 5
        assert server.metric("cubeprobe_worker_restarts_total", reason="recycled") == 2
