"""Redis stopped and restarted under load; the shared tier's byte budget (LRU)."""

from __future__ import annotations

import asyncio
import threading
import time
from contextlib import ExitStack
from pathlib import Path

import httpx
import pytest

from app.store.base import StoredResult
from app.store.redis_tier import RedisTier
from tests.service.conftest import run_server, unique_request
from tests.waiting import wait_until

from .conftest import RedisServer, run_redis, run_worker, wait_for_processes, worker_processes

pytestmark = pytest.mark.slow


def test_redis_down_gives_only_503_with_retry_after_then_full_service(tmp_path: Path) -> None:
    with (
        run_redis(tmp_path) as r,
        run_worker(r, tmp_path, concurrency=1),
        run_server(tmp_path, broker_url=r.url, workers=0, retry_after_s=1) as api,
    ):
        stored = unique_request(size=8)
        assert httpx.post(f"{api.url}/cubemap", json=stored, timeout=30).status_code == 200
        phase = ["up"]
        seen: list[tuple[str, int, str | None]] = []
        stop = threading.Event()

        def load() -> None:
            with httpx.Client(base_url=api.url, timeout=30) as http:
                while not stop.is_set():
                    now = phase[0]
                    answer = http.post("/cubemap", json=unique_request(size=8))
                    seen.append((now, answer.status_code, answer.headers.get("retry-after")))
                    if answer.status_code == 503:
                        assert answer.json()["type"].startswith("urn:cubeprobe:problem:")
                        time.sleep(0.05)

        thread = threading.Thread(target=load)
        thread.start()
        try:

            def answered(in_phase: str, n: int, status: int | None = None) -> bool:
                return sum(p == in_phase and status in (None, s) for p, s, _ in seen) >= n

            wait_until(lambda: answered("up", 3, 200), what="renders while Redis is up")
            phase[0] = "stopping"
            r.stop()
            time.sleep(0.5)  # answers in flight as Redis goes are not judged
            phase[0] = "down"
            wait_until(lambda: answered("down", 5), what="answers while Redis is down")
            # a result the replica holds itself still serves while Redis is down
            hit = httpx.post(f"{api.url}/cubemap", json=stored, timeout=30)
            assert hit.status_code == 200 and hit.headers["x-cache"] == "hit"
            # readiness reads the health snapshot the replica refreshes each second
            ready = wait_until(
                lambda: (got := httpx.get(f"{api.url}/readyz", timeout=10)).status_code == 503
                and got,
                timeout=15,
                what="/readyz reporting the broker down",
            )
            assert ready.json()["dependencies"]["broker"] == "down"
            phase[0] = "restarting"
            r.start()
            wait_for_processes(r, 1)  # the worker reconnects and heartbeats again
            phase[0] = "back"
            wait_until(
                lambda: sum(1 for p, s, _ in seen[-5:] if p == "back" and s == 200) == 5,
                what="full service once Redis is back",
            )
        finally:
            stop.set()
            thread.join(timeout=60)
    statuses = {s for _, s, _ in seen}
    assert statuses <= {200, 503}, seen
    down = [(s, ra) for p, s, ra in seen if p == "down"]
    assert down and all(s == 503 and ra == "1" for s, ra in down), down
    assert any(p == "up" and s == 200 for p, s, _ in seen)


def test_redis_killed_with_tasks_queued_loses_none_with_its_append_only_file(
    tmp_path: Path,
) -> None:
    """No worker yet: the batch's tasks wait in Redis. Redis is killed with SIGKILL and
    restarted on its AOF; a worker then started renders every item, each once."""
    from tests.batches.conftest import all_items, grid_batch, submit, wait_for

    with ExitStack() as stack:
        r = stack.enter_context(run_redis(tmp_path, aof=True))
        first = run_worker(r, tmp_path, concurrency=1)
        first.__enter__()  # the replica is ready only once it has seen a worker ...
        api = stack.enter_context(run_server(tmp_path, broker_url=r.url, workers=0))
        http = stack.enter_context(api.client())
        first.__exit__(None, None, None)  # ... which then leaves: tasks now wait in Redis
        batch = submit(http, grid_batch((2, 1, 2), size=8))
        client = r.client()
        deadline = time.monotonic() + 30
        while client.llen("batch") < 1:  # the replica has published (a window of) its tasks
            assert time.monotonic() < deadline, "no batch task reached Redis"
            time.sleep(0.05)
        queued = client.lrange("batch", 0, -1)
        r.stop()  # kill -9
        r.start()  # the same directory: it reads its append-only file
        after = r.client().lrange("batch", 0, -1)
        assert set(queued) <= set(after) and len(after) >= len(queued), (queued, after)
        with run_worker(r, tmp_path, concurrency=1):
            final = wait_for(http, batch["id"], timeout=120)
        assert final["status"] == "done", final
        items = all_items(http, batch["id"])
        assert len(items) == 4 and all(i["status"] == "done" for i in items), items


def _result(n: int) -> StoredResult:
    return StoredResult(bytes([n]) * 1000, "image/png", "png", 1.0, 1.0, f"p{n}.png")


def test_shared_tier_keeps_its_byte_budget_least_recently_used_first(tmp_path: Path) -> None:
    import redis.asyncio

    keys = [f"{n:064x}" for n in range(4)]

    async def scenario(url: str) -> None:
        client = redis.asyncio.Redis.from_url(url)
        tier = RedisTier(client, max_bytes=3 * 1200)  # three entries of ~1.1 kB
        for n in range(3):
            await tier.put(keys[n], _result(n))
        assert await tier.get(keys[0]) == _result(0)  # 0 is now the most recently used
        await tier.put(keys[3], _result(3))  # evicts 1, the least recently used
        assert await tier.get(keys[1]) is None
        for n in (0, 2, 3):
            assert await tier.get(keys[n]) == _result(n)
        stats = tier.stats()["shared"]
        assert stats.entries == 3 and stats.evictions == 1 and stats.bytes <= 3 * 1200
        # a corrupt entry is a miss and is deleted, never served
        await client.set("cubeprobe:result:" + keys[0], b"garbage")
        assert await tier.get(keys[0]) is None
        assert tier.stats()["shared"].corrupt == 1
        assert not await client.exists("cubeprobe:result:" + keys[0])
        # so is a well-formed entry with one byte of its data flipped: only the checksum
        # (sha256 of meta and data) tells it from the real one
        stored = await client.get("cubeprobe:result:" + keys[3])
        assert isinstance(stored, bytes)
        blob = bytearray(stored)
        blob[-1] ^= 0x01
        await client.set("cubeprobe:result:" + keys[3], bytes(blob))
        assert await tier.get(keys[3]) is None
        assert tier.stats()["shared"].corrupt == 2
        assert not await client.exists("cubeprobe:result:" + keys[3])
        await client.aclose()

    with run_redis(tmp_path) as r:
        asyncio.run(scenario(r.url))
        r.stop()

        # Redis gone: a miss counted as an error, never an exception
        async def down() -> None:
            tier = RedisTier(redis.asyncio.Redis.from_url(r.url, socket_connect_timeout=1), 10**6)
            assert await tier.get(keys[2]) is None
            await tier.put(keys[2], _result(2))
            assert tier.stats()["shared"].errors >= 1 and tier.down

        asyncio.run(down())


def remote(r: RedisServer) -> dict[str, object]:
    return {"broker_url": r.url, "workers": 0}


def test_the_deadline_kills_the_render_504_and_processes_recycle(tmp_path: Path) -> None:
    (tmp_path / "strict").mkdir()
    (tmp_path / "patient").mkdir()
    with (
        run_redis(tmp_path) as r,
        run_worker(r, tmp_path, concurrency=1, test_render_delay_s=1.5, recycle_after=2),
        run_server(tmp_path / "strict", render_deadline_s=0.5, **remote(r)) as strict,
        run_server(tmp_path / "patient", render_deadline_s=30, **remote(r)) as patient,
    ):

        def replaced(old: int) -> int:
            """The pid of the one process that took `old`'s place."""

            def one_new() -> int:
                found = worker_processes(r)
                if len(found) == 1 and found[0]["pid"] != old and found[0]["state"] == "ready":
                    return int(found[0]["pid"])
                return 0

            return wait_until(one_new, what=f"a ready process in place of {old}")

        pid = worker_processes(r)[0]["pid"]
        late = httpx.post(f"{strict.url}/cubemap", json=unique_request(size=8), timeout=60)
        assert late.status_code == 504, late.text
        assert late.json()["type"] == "urn:cubeprobe:problem:render-timeout"
        fresh = replaced(pid)  # the process past its deadline was killed and replaced
        for _ in range(2):
            ok = httpx.post(f"{patient.url}/cubemap", json=unique_request(size=8), timeout=60)
            assert ok.status_code == 200, ok.text
        replaced(fresh)  # recycle_after=2: that process is replaced after two renders
        ok = httpx.post(f"{patient.url}/cubemap", json=unique_request(size=8), timeout=60)
        assert ok.status_code == 200, ok.text
