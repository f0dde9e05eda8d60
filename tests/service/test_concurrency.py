"""What it must show, 3 and 6: single flight and backpressure, on a server whose renders are
slow (CPTEST_RENDER_DELAY_S, a test-only plug-in no request can reach: tests/hooks)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from tests.waiting import wait_until

from .conftest import LiveServer, run_server, unique_request

DELAY_S = 2.0  # the window in which a test's callers must all have arrived


def _wait_for(predicate: Callable[[], bool], what: str, timeout: float = 60.0) -> None:
    """Poll the server's own state (not the clock) until `predicate` holds."""
    wait_until(predicate, timeout, what, interval=0.01)


def _busy(server: LiveServer) -> float:
    return server.metric("cubeprobe_workers", state="busy")


@pytest.fixture(scope="module")
def slow_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    tmp: Path = tmp_path_factory.mktemp("slow")
    released = _released(tmp)  # a test that removes it holds every render until it is back
    released.touch()
    with run_server(
        tmp,
        workers=1,
        queue_size=2,
        test_render_delay_s=DELAY_S,
        test_render_hold_file=released,
        retry_after_s=3,
    ) as s:
        yield s


def _released(tmp: Path) -> Path:
    return tmp / "released"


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

    left = threading.Event()

    def impatient() -> str:
        try:
            with httpx.Client(base_url=slow_server.url, timeout=DELAY_S / 4) as http:
                http.post("/cubemap", json=req)
        except httpx.TimeoutException:
            return "gave up"
        finally:
            left.set()
        return "answered"

    _wait_for(lambda: _busy(slow_server) == 0, "an idle worker")
    with ThreadPoolExecutor(3) as pool:
        gone = pool.submit(impatient)
        # The impatient caller leads: its render is on the worker before anyone else asks.
        _wait_for(lambda: _busy(slow_server) == 1 or left.is_set(), "the leader's render")
        assert not left.is_set(), "the leader gave up before its render started"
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
    # One render runs and two wait (queue_size=2): three are accepted, then the queue is full
    # (seen in the server's own gauges, not guessed from the clock) and the rest are refused.
    accepted_bodies = [unique_request() for _ in range(3)]
    refused_bodies = [unique_request() for _ in range(7)]
    latencies: list[float] = []
    errors: list[BaseException] = []
    stop = threading.Event()

    def watch_health() -> None:
        try:
            with httpx.Client(base_url=slow_server.url, timeout=5) as http:
                while not stop.is_set():
                    t0 = time.perf_counter()
                    assert http.get("/healthz").status_code == 200
                    latencies.append(time.perf_counter() - t0)
                    time.sleep(0.02)
        except BaseException as exc:  # re-raised in the test's thread below
            errors.append(exc)

    def queued() -> float:
        return slow_server.metric("cubeprobe_queue_depth", priority="interactive")

    _wait_for(lambda: _busy(slow_server) == 0 and queued() == 0, "an idle pool")
    released = _released(slow_server.data_dir.parent)
    released.unlink()  # the renders wait until the refusals are in, however slow the machine
    watcher = threading.Thread(target=watch_health)
    watcher.start()
    try:
        with ThreadPoolExecutor(3) as pool:
            accepted = [pool.submit(_post_all, slow_server.url, [b], 30) for b in accepted_bodies]
            _wait_for(lambda: _busy(slow_server) == 1 and queued() == 2, "a full queue")
            with httpx.Client(base_url=slow_server.url, timeout=5) as http:
                assert http.get("/readyz").status_code == 503, "/readyz must report it"
            refused = _post_all(slow_server.url, refused_bodies, timeout=20)
            assert queued() == 2 and _busy(slow_server) == 1, "the queue drained meanwhile"
            released.touch()
            ok = [f.result(timeout=60)[0] for f in accepted]
    finally:
        released.touch()
        stop.set()
        watcher.join(timeout=10)
    if errors:
        raise errors[0]
    assert [r.status_code for r in ok] == [200] * 3
    assert [r.status_code for r in refused] == [503] * 7
    for r in refused:
        assert r.headers["retry-after"] == "3"
        assert r.headers["content-type"] == "application/problem+json"
        assert r.json()["type"].endswith("queue-full")
    assert latencies, "the health watcher never ran"
    # /healthz never waits for the pool: it answers well inside one render delay, even on a
    # loaded machine (a tight millisecond bound here was flaky on a shared 2-core CI box).
    assert max(latencies) < DELAY_S / 2, f"/healthz took {max(latencies) * 1e3:.0f} ms"
    assert slow_server.metric("cubeprobe_queue_rejected_total") >= len(refused)
    # Load shedding is logged as a rate-limited warning, not one error line per 503.
    logged = [json.loads(line) for line in slow_server.log().splitlines() if line.startswith("{")]
    shed = [e for e in logged if "QueueFull" in e["msg"] or "queue-full" in e["msg"]]
    assert not [e for e in shed if e["level"] == "error"], shed[:3]
    assert 1 <= len(shed) <= 2 < len(refused), shed
