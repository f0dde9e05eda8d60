"""A queued remote batch render is promoted when an interactive request joins its single
flight, as the local pool's is (tests/service/test_render_service.py): real Redis, one real
Celery worker process rendering slowly, one replica without a local pool."""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.batches.conftest import scene, submit, unique_defaults, wait_for
from tests.service.conftest import run_server
from tests.waiting import wait_until

from .conftest import run_redis, run_worker, worker_processes

pytestmark = pytest.mark.slow

ITEMS = 6
DELAY_S = 0.4  # per render: the batch takes about ITEMS * DELAY_S on the one process


def _wait_queued(client: Any, queue: str, n: int, timeout: float = 60) -> None:
    wait_until(
        lambda: client.llen(queue) >= n,
        timeout,
        lambda: f"{queue} to hold {n} tasks (has {client.llen(queue)})",
    )


def _newest_queued(client: Any, queue: str) -> tuple[str, str]:
    """(request JSON, cache key) of the task a worker would take last: the head of the list
    (kombu LPUSHes and its workers BRPOP). Read from kombu's message, not guessed from the
    order the batch's items were sent in, which their concurrent sends do not fix."""
    message = json.loads(client.lindex(queue, 0))
    assert message["properties"]["body_encoding"] == "base64"
    args, _kwargs, _embed = json.loads(base64.b64decode(message["body"]))
    return args[0], args[1]


def test_an_interactive_request_promotes_the_queued_remote_batch_item(tmp_path: Path) -> None:
    defaults = unique_defaults(size=16)
    positions = [[float(i), 1.0, 0.0] for i in range(ITEMS)]
    body = {"scene": scene(), "defaults": defaults, "probes": [{"position": p} for p in positions]}
    with (
        run_redis(tmp_path) as r,
        run_worker(r, tmp_path, test_render_delay_s=DELAY_S),
        run_server(tmp_path, broker_url=r.url, workers=0, batch_in_flight=ITEMS) as api,
        api.client() as http,
    ):
        redis = r.client()
        batch = submit(http, body)
        # one task held by the worker process (prefetch 1), the others on the batch list
        _wait_queued(redis, "batch", ITEMS - 1)
        # the same probe as the batch item queued behind all the others
        request_json, key = _newest_queued(redis, "batch")
        position = json.loads(request_json)["position"]
        single = {**defaults, "scene": scene(), "position": position}
        answer = http.post("/cubemap", json=single, timeout=60)
        left = redis.llen("batch")
        assert answer.status_code == 200, answer.text
        assert answer.headers["x-cache"] == "hit"  # it joined the batch item's render
        # Promoted, it was rendered next, ahead of the batch items queued before it; at
        # batch priority it would have waited for all of them (the list would be empty).
        assert left >= ITEMS - 4, left
        final = wait_for(http, batch["id"], timeout=60)
        assert final["status"] == "done" and final["done"] == ITEMS, final
        # The batch's own copy of the promoted item found the result stored: no second render.
        assert sum(p["renders"] for p in worker_processes(r)) == ITEMS
        assert answer.headers["etag"] == f'"{key}"'  # that very item's render
        stored = httpx.get(api.url + answer.headers["location"], timeout=10)
        assert stored.content == answer.content
