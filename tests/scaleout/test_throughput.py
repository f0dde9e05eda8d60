"""Renders per second through the queue grow with the worker processes (the queue path is
not the bottleneck): with a 0.2 s render delay, 4 processes give >= 3.5x what 1 gives."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import run_server, unique_request

from .conftest import run_redis, run_worker

pytestmark = pytest.mark.slow

DELAY_S = 0.2
RENDERS = 64  # enough that the ramp at start and end weighs little


def _renders_per_s(url: str, processes: int) -> float:
    bodies = [unique_request(size=2) for _ in range(RENDERS)]
    with httpx.Client(base_url=url, timeout=60) as http, ThreadPoolExecutor(RENDERS) as pool:
        warm = [unique_request(size=2) for _ in range(processes)]  # one for each process
        assert {a.status_code for a in pool.map(lambda b: http.post("/cubemap", json=b), warm)} == {
            200
        }
        started = time.monotonic()
        answers = list(pool.map(lambda b: http.post("/cubemap", json=b), bodies))
        elapsed = time.monotonic() - started
    assert [a.status_code for a in answers] == [200] * RENDERS
    assert all(a.headers["x-cache"] == "miss" for a in answers)
    return RENDERS / elapsed


def test_four_worker_processes_give_at_least_3_5_times_the_renders_per_second(
    tmp_path: Path,
) -> None:
    rates = {}
    with run_redis(tmp_path) as r, ExitStack() as first:
        # the replica is ready (GET /readyz) only once a worker process is
        first.enter_context(run_worker(r, tmp_path, concurrency=1, test_render_delay_s=DELAY_S))
        with run_server(tmp_path, broker_url=r.url, workers=0, queue_size=RENDERS * 2) as api:
            rates[1] = _renders_per_s(api.url, 1)
            first.close()
            while r.client().keys("cubeprobe:worker:*"):  # its records expire
                time.sleep(0.2)
            with run_worker(r, tmp_path, concurrency=4, test_render_delay_s=DELAY_S):
                rates[4] = _renders_per_s(api.url, 4)
    assert rates[4] >= 3.5 * rates[1], rates
