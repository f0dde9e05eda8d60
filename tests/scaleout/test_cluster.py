"""Two API replicas and two Celery worker processes on one Redis (the `cluster` fixture)."""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.batches.conftest import grid_batch, submit, wait_for
from tests.service.conftest import metric_value, run_server, unique_request
from tests.waiting import wait_until

from .conftest import KILL_EXPOSURE, SLOW_S, Cluster, wait_for_processes, worker_processes

pytestmark = pytest.mark.slow


def post(url: str, body: dict[str, Any], timeout: float = 60) -> httpx.Response:
    return httpx.post(f"{url}/cubemap", json=body, timeout=timeout)


def test_identical_concurrent_posts_to_both_replicas_render_once(cluster: Cluster) -> None:
    body = unique_request(size=16)
    urls = [cluster.a.url, cluster.b.url] * 3
    with ThreadPoolExecutor(len(urls)) as pool:
        answers = list(pool.map(lambda url: post(url, body), urls))
    assert [r.status_code for r in answers] == [200] * len(urls), answers[0].text
    caches = [r.headers["x-cache"] for r in answers]
    assert caches.count("miss") == 1, caches
    assert len({r.content for r in answers}) == 1
    assert len({r.headers["etag"] for r in answers}) == 1


def test_replica_b_serves_replica_a_result_as_a_hit(cluster: Cluster) -> None:
    body = unique_request(size=16)
    first = post(cluster.a.url, body)
    assert first.status_code == 200 and first.headers["x-cache"] == "miss"
    renders_before = sum(p["renders"] for p in worker_processes(cluster.redis))
    second = post(cluster.b.url, body)
    assert second.status_code == 200 and second.headers["x-cache"] == "hit"
    assert second.content == first.content
    # and B's GET of the stored result by key, which B never rendered
    stored = httpx.get(cluster.b.url + first.headers["location"], timeout=10)
    assert stored.status_code == 200 and stored.content == first.content
    assert sum(p["renders"] for p in worker_processes(cluster.redis)) == renders_before


def _busy_pid(cluster: Cluster, timeout: float = 60) -> int:
    def busy() -> int:
        pids = [p["pid"] for p in worker_processes(cluster.redis) if p["state"] == "busy"]
        return int(pids[0]) if pids else 0

    return wait_until(busy, timeout, "a worker process busy", interval=0.01)


def test_kill_9_mid_render_is_answered_by_redelivery(cluster: Cluster) -> None:
    body = unique_request(size=16)
    answer: list[httpx.Response] = []
    thread = threading.Thread(target=lambda: answer.append(post(cluster.a.url, body)))
    started = time.monotonic()
    thread.start()
    os.kill(_busy_pid(cluster), signal.SIGKILL)  # during its CPTEST_RENDER_DELAY_S
    thread.join(timeout=60)
    assert answer and answer[0].status_code == 200, answer and answer[0].text
    assert answer[0].headers["x-cache"] == "miss"
    assert time.monotonic() - started < 20  # the replicas' render deadline
    wait_for_processes(cluster.redis, 2)  # the killed process was replaced
    again = post(cluster.b.url, unique_request(size=16))
    assert again.status_code == 200


def test_a_request_that_kills_every_worker_stops_after_two_deliveries(cluster: Cluster) -> None:
    client = cluster.redis.client()
    before = set(client.scan_iter(match="cubeprobe:deliveries:*"))
    answer = post(cluster.a.url, unique_request(size=16, exposure=KILL_EXPOSURE))
    assert answer.status_code == 500, answer.text
    problem = answer.json()
    assert problem["type"] == "urn:cubeprobe:problem:render-failed"
    new = set(client.scan_iter(match="cubeprobe:deliveries:*")) - before
    assert len(new) == 1
    # two deliveries that each killed their process, then the third refused it unrendered
    assert int(client.get(new.pop())) == 3
    wait_for_processes(cluster.redis, 2)
    # the error is not cached: the next identical request is tried again (and refused again)
    assert post(cluster.b.url, unique_request(size=16)).status_code == 200


def test_readyz_and_metrics_report_the_remote_parts(cluster: Cluster) -> None:
    wait_for_processes(cluster.redis, 2)

    def both_workers_seen() -> dict[str, Any] | None:  # the replica's snapshot: every second
        ready = cluster.a.readyz()
        workers = ready.get("workers", [])
        return ready if len(workers) == 2 and all(w["renderer"] for w in workers) else None

    ready = wait_until(both_workers_seen, what="the replica's snapshot of both workers")
    assert ready["status"] == "ready"
    assert ready["dependencies"] == {"broker": "up", "shared_cache": "up"}
    assert len(ready["workers"]) == 2 and all(w["renderer"] for w in ready["workers"])
    text = httpx.get(f"{cluster.a.url}/metrics", timeout=10).text
    assert 'cubeprobe_queue_depth{priority="interactive"}' in text
    assert 'cubeprobe_queue_depth{priority="batch"}' in text
    assert metric_value(text, "cubeprobe_remote_render_duration_seconds_count") >= 1
    assert metric_value(text, "cubeprobe_cache_hits_total", tier="shared") >= 1


def test_a_batch_through_remote_workers_matches_the_local_pool(
    cluster: Cluster, tmp_path: Path
) -> None:
    body = grid_batch((2, 1, 2), size=16)
    with cluster.a.client() as http:
        remote = submit(http, body)
        final = wait_for(http, remote["id"], timeout=60 + 4 * SLOW_S)
        assert final["status"] == "done", final
        remote_zip = http.get(f"/batches/{remote['id']}/archive").content
    with run_server(tmp_path, workers=1) as local, local.client() as http:
        job = submit(http, body)
        assert wait_for(http, job["id"])["status"] == "done"
        local_zip = http.get(f"/batches/{job['id']}/archive").content
        assert local.renders() == 4  # its own cache: rendered here, not fetched
    assert remote_zip == local_zip
