"""Renders per second through the queue grow with the worker processes (the queue path is
not the bottleneck): with a 0.75 s render delay, 4 processes give >= 3.5x what 1 gives.
The delay is long beside a render's own CPU time (size 2) and the replica's per-request work,
so a loaded machine (the replica then serves 8 requests a second, not 20, where 4 processes
need 5.3) leaves the ratio the queue's.

The rate is the steady one: the slope of completed renders against time over the middle
half of the completions (a least-squares line). The whole run's wall time would also count
the ramp, while the replica takes in all requests at once and the last ones drain, which
weighs four times as much against 4 processes (their run is a quarter as long) and made
the ratio depend on the machine's load rather than on the queue."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.service.conftest import run_server, unique_request

from .conftest import run_redis, run_worker

pytestmark = pytest.mark.slow

DELAY_S = 0.75
RENDERS_PER_PROCESS = 12  # 6 rounds of renders in the middle half, whatever the processes
CLIENTS = 64


def _renders_per_s(url: str, processes: int) -> float:
    bodies = [unique_request(size=2) for _ in range(RENDERS_PER_PROCESS * processes)]
    with httpx.Client(base_url=url, timeout=120) as http, ThreadPoolExecutor(CLIENTS) as pool:

        def post(body: dict[str, object]) -> tuple[httpx.Response, float]:
            answer = http.post("/cubemap", json=body)
            return answer, time.monotonic()

        warm = [unique_request(size=2) for _ in range(processes)]  # one for each process
        assert {a.status_code for a, _ in pool.map(post, warm)} == {200}
        done = list(pool.map(post, bodies))
    assert [a.status_code for a, _ in done] == [200] * len(bodies)
    assert all(a.headers["x-cache"] == "miss" for a, _ in done)
    times = np.sort([t for _, t in done])
    middle = slice(len(times) // 4, len(times) - len(times) // 4)
    slope, _ = np.polyfit(times[middle], np.arange(len(times))[middle], 1)
    return float(slope)


def test_four_worker_processes_give_at_least_3_5_times_the_renders_per_second(
    tmp_path: Path,
) -> None:
    rates = {}
    with run_redis(tmp_path) as r, ExitStack() as first:
        # the replica is ready (GET /readyz) only once a worker process is
        first.enter_context(run_worker(r, tmp_path, concurrency=1, test_render_delay_s=DELAY_S))
        queue = RENDERS_PER_PROCESS * 4 * 2
        with run_server(tmp_path, broker_url=r.url, workers=0, queue_size=queue) as api:
            rates[1] = _renders_per_s(api.url, 1)
            first.close()
            while r.client().keys("cubeprobe:worker:*"):  # its records expire
                time.sleep(0.2)
            with run_worker(r, tmp_path, concurrency=4, test_render_delay_s=DELAY_S):
                rates[4] = _renders_per_s(api.url, 4)
    print(f"renders/s: 1 process {rates[1]:.2f}, 4 processes {rates[4]:.2f}, "
          f"{rates[4] / rates[1]:.2f}x")  # fmt: skip
    assert rates[4] >= 3.5 * rates[1], rates
    assert rates[1] <= 1.05 / DELAY_S, rates  # the delay holds: the rate is the queue's
