"""The shared tier and the leases without a broker: replicas with their own local pools,
and a local pool next to a broker as the fallback while Redis is down."""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import run_server, unique_request
from tests.waiting import wait_until

from .conftest import run_redis

pytestmark = pytest.mark.slow


def test_replicas_with_local_pools_share_results_and_single_flight(tmp_path: Path) -> None:
    with run_redis(tmp_path) as r:
        shared = {"shared_cache_url": r.url, "workers": 1, "test_render_delay_s": 0.5}
        (tmp_path / "a").mkdir()
        (tmp_path / "b").mkdir()
        with (
            run_server(tmp_path / "a", **shared) as a,
            run_server(tmp_path / "b", **shared) as b,
        ):
            body = unique_request(size=16)
            with ThreadPoolExecutor(4) as pool:
                answers = list(
                    pool.map(
                        lambda url: httpx.post(f"{url}/cubemap", json=body, timeout=60),
                        [a.url, b.url, a.url, b.url],
                    )
                )
            assert [x.status_code for x in answers] == [200] * 4
            assert [x.headers["x-cache"] for x in answers].count("miss") == 1
            assert a.renders() + b.renders() == 1
            assert b.readyz()["dependencies"] == {"shared_cache": "up"}


def test_a_lease_whose_holder_died_is_taken_over(tmp_path: Path) -> None:
    with run_redis(tmp_path) as r:
        settings = {"shared_cache_url": r.url, "workers": 1, "lease_s": 1.5}
        (tmp_path / "a").mkdir()
        (tmp_path / "b").mkdir()
        with (
            run_server(tmp_path / "a", test_render_delay_s=30, **settings) as a,
            run_server(tmp_path / "b", **settings) as b,
        ):
            body = unique_request(size=16)

            def doomed() -> None:
                try:
                    httpx.post(f"{a.url}/cubemap", json=body, timeout=60)
                except httpx.TransportError:
                    pass  # A is killed before it answers

            threading.Thread(target=doomed, daemon=True).start()
            client = r.client()
            wait_until(
                lambda: list(client.scan_iter(match="cubeprobe:lease:*")),
                what="replica A's lease",
            )
            waiting: list[httpx.Response] = []
            thread = threading.Thread(
                target=lambda: waiting.append(httpx.post(f"{b.url}/cubemap", json=body, timeout=60))
            )
            thread.start()
            time.sleep(0.5)
            assert not waiting  # B waits for A's lease
            os.killpg(a.proc.pid, signal.SIGKILL)  # A and its worker die mid-render
            killed = time.monotonic()
            thread.join(timeout=30)
            assert waiting and waiting[0].status_code == 200, waiting
            assert waiting[0].headers["x-cache"] == "miss"  # B rendered it, once
            assert time.monotonic() - killed < 10


def test_a_local_pool_renders_while_the_broker_is_down(tmp_path: Path) -> None:
    with run_redis(tmp_path) as r, run_server(tmp_path, broker_url=r.url, workers=1) as api:
        r.stop()
        answer = httpx.post(f"{api.url}/cubemap", json=unique_request(size=16), timeout=60)
        assert answer.status_code == 200 and answer.headers["x-cache"] == "miss"

        def broker_seen_down() -> httpx.Response | None:  # the snapshot: every second
            ready = httpx.get(f"{api.url}/readyz", timeout=10)
            return ready if ready.json()["dependencies"]["broker"] == "down" else None

        ready = wait_until(broker_seen_down, what="readyz reporting the broker down")
        assert ready.status_code == 200
        assert ready.json()["dependencies"]["broker"] == "down"
