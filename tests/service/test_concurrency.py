"""What it must show, 3 and 6: single flight and backpressure, on a server whose renders are
slow (CUBEPROBE_TEST_RENDER_DELAY_S, a settings-only switch no request can reach)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from .conftest import LiveServer, run_server, unique_request

DELAY_S = 1.0


@pytest.fixture(scope="module")
def slow_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    tmp: Path = tmp_path_factory.mktemp("slow")
    with run_server(
        tmp, workers=1, queue_size=2, test_render_delay_s=DELAY_S, retry_after_s=3
    ) as s:
        yield s


def _post_all(url: str, bodies: list[dict], timeout: float = 30.0) -> list[httpx.Response]:
    barrier = threading.Barrier(len(bodies))

    def one(body: dict) -> httpx.Response:
        with httpx.Client(base_url=url, timeout=timeout) as http:
            barrier.wait(timeout=10)
            return http.post("/cubemap", json=body)

    with ThreadPoolExecutor(len(bodies)) as pool:
        return list(pool.map(one, bodies))


def test_eight_identical_requests_render_once(slow_server: LiveServer) -> None:
    req = unique_request()
    before = slow_server.renders()
    shared_before = slow_server.metric("cubeprobe_singleflight_shared_total")
    responses = _post_all(slow_server.url, [req] * 8)
    assert [r.status_code for r in responses] == [200] * 8
    assert slow_server.renders() == before + 1
    caches = sorted(r.headers["x-cache"] for r in responses)
    assert caches == ["hit"] * 7 + ["miss"]
    assert len({r.content for r in responses}) == 1
    assert len({r.headers["etag"] for r in responses}) == 1
    assert slow_server.metric("cubeprobe_singleflight_shared_total") == shared_before + 7


def test_a_waiter_that_disconnects_does_not_cancel_the_render(slow_server: LiveServer) -> None:
    req = unique_request()
    before = slow_server.renders()

    def impatient() -> str:
        try:
            with httpx.Client(base_url=slow_server.url, timeout=0.3) as http:
                http.post("/cubemap", json=req)
        except httpx.TimeoutException:
            return "gave up"
        return "answered"

    with ThreadPoolExecutor(3) as pool:
        gone = pool.submit(impatient)  # the first caller leads the flight, then leaves
        time.sleep(0.1)
        patient = [pool.submit(_post_all, slow_server.url, [req]) for _ in range(2)]
        assert gone.result(timeout=30) == "gave up"
        results = [f.result(timeout=30)[0] for f in patient]
    assert [r.status_code for r in results] == [200, 200]
    assert all(r.headers["x-cache"] == "hit" for r in results)
    assert slow_server.renders() == before + 1
    with httpx.Client(base_url=slow_server.url, timeout=30) as http:
        assert http.post("/cubemap", json=req).headers["x-cache"] == "hit"
    assert slow_server.renders() == before + 1


def test_full_queue_answers_503_with_retry_after(slow_server: LiveServer) -> None:
    # One render runs and two wait (queue_size=2); the rest must be refused at once.
    bodies = [unique_request() for _ in range(10)]
    latencies: list[float] = []
    ready_codes: list[int] = []
    stop = threading.Event()

    def watch_health() -> None:
        with httpx.Client(base_url=slow_server.url, timeout=5) as http:
            while not stop.is_set():
                t0 = time.perf_counter()
                assert http.get("/healthz").status_code == 200
                latencies.append(time.perf_counter() - t0)
                ready_codes.append(http.get("/readyz").status_code)
                time.sleep(0.02)

    watcher = threading.Thread(target=watch_health)
    watcher.start()
    try:
        time.sleep(0.2)
        started = time.monotonic()
        responses = _post_all(slow_server.url, bodies, timeout=20)
        elapsed = time.monotonic() - started
        time.sleep(0.2)
    finally:
        stop.set()
        watcher.join(timeout=10)
    codes = [r.status_code for r in responses]
    ok = [r for r in responses if r.status_code == 200]
    refused = [r for r in responses if r.status_code == 503]
    assert len(ok) + len(refused) == 10, codes
    assert 1 <= len(ok) <= 3, codes  # one worker + a queue of two
    assert len(refused) >= 7, codes
    for r in refused:
        assert r.headers["retry-after"] == "3"
        assert r.headers["content-type"] == "application/problem+json"
        assert r.json()["type"].endswith("queue-full")
    # Nothing hung: the accepted ones took about len(ok) render delays.
    assert elapsed < len(ok) * DELAY_S + 8
    assert latencies, "the health watcher never ran"
    # /healthz never waits for the pool: it answers well inside one render delay, even on a
    # loaded machine (a tight millisecond bound here was flaky on a shared 2-core CI box).
    assert max(latencies) < DELAY_S / 2, f"/healthz took {max(latencies) * 1e3:.0f} ms"
    assert 503 in ready_codes, "/readyz never reported the saturated queue"
    assert slow_server.metric("cubeprobe_queue_rejected_total") >= len(refused)
    # Load shedding is logged as a rate-limited warning, not one error line per 503.
    logged = [json.loads(line) for line in slow_server.log().splitlines() if line.startswith("{")]
    shed = [e for e in logged if "QueueFull" in e["msg"] or "queue-full" in e["msg"]]
    assert not [e for e in shed if e["level"] == "error"], shed[:3]
    assert 1 <= len(shed) <= 2 < len(refused), shed
