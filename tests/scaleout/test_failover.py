"""A lost worker machine costs seconds (issue 23): every process of a `cubeprobe worker`
(its main process and its pool) killed with SIGKILL or stopped with SIGSTOP mid-render; its
tasks go to a live worker within 10 s. A long render on a live worker is never handed to
another (app/scaleout/task_lease.py, reaper.py).

The live worker is one module-wide `spare`, started beside the replica: it takes no task
(its consumers cancelled through Celery's remote control) until a test has its doomed
machine holding the request, so each test starts one worker, not two."""

from __future__ import annotations

import json
import os
import signal
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest

from app.scaleout.celery_app import QUEUES
from app.settings import ServiceSettings
from tests.service.conftest import LiveServer, run_server, unique_request
from tests.waiting import DEFAULT_S, wait_until

from .conftest import (
    RedisServer,
    Worker,
    enter_together,
    run_redis,
    run_worker,
    worker_processes,
)

pytestmark = pytest.mark.slow

SPEC_S = 10.0  # issue 23: answered (or redelivered) within 10 s of the machine's loss
HELD_S = 120  # render delay of the machine that is lost: it never finishes by itself
LEASES = "cubeprobe:task-lease:*"
SPARE_N = 2  # the spare's pool processes
# the replica's reaper puts a task back once its lease has been gone this long (the default)
GRACE_S = ServiceSettings.model_fields["task_lease_s"].default


@dataclass
class Spare:
    """The live machine: a worker whose consumers are off unless a test turns them on."""

    worker: Worker
    control: Any  # a Celery app on the broker, for remote control only

    @property
    def name(self) -> str:
        return f"cubeprobe@{socket.gethostname()}-{self.worker.proc.pid}"  # worker_cli's

    def _tell(self, command: str) -> None:
        for queue in QUEUES:
            replies = getattr(self.control.control, command)(
                queue, destination=[self.name], reply=True, timeout=DEFAULT_S
            )
            assert replies, f"{command} {queue}: no reply from {self.name}"

    @contextmanager
    def taking(self) -> Iterator[None]:
        """Its consumers on for the block."""
        self._tell("add_consumer")
        try:
            yield
        finally:
            self._tell("cancel_consumer")


@dataclass
class Env:
    redis: RedisServer
    api: LiveServer
    tmp: Path
    spare: Spare


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Env]:
    """Redis, one replica and the spare, the two started side by side (the replica is
    ready once it has seen a worker). Each test starts the machine it loses."""
    from celery import Celery

    tmp = tmp_path_factory.mktemp("failover")
    (tmp / "api").mkdir()
    with ExitStack() as stack:
        r = stack.enter_context(run_redis(tmp))
        worker, api = enter_together(
            stack,
            run_worker(r, tmp, SPARE_N),
            run_server(tmp / "api", broker_url=r.url, workers=0, render_deadline_s=150),
        )
        control = Celery(broker=r.url)
        stack.callback(control.close)
        spare = Spare(worker, control)
        spare._tell("cancel_consumer")
        yield Env(r, api, tmp, spare)


def requeued(api: LiveServer) -> float:
    return api.metric("cubeprobe_remote_tasks_requeued_total")


@dataclass
class Call:
    """One POST /cubemap in a thread; when it was answered."""

    url: str
    body: dict[str, Any]
    answer: httpx.Response | None = None
    at: float = 0.0
    thread: threading.Thread = field(init=False)

    def __post_init__(self) -> None:
        self.thread = threading.Thread(target=self._run)
        self.thread.start()

    def _run(self) -> None:
        self.answer = httpx.post(f"{self.url}/cubemap", json=self.body, timeout=300)
        self.at = time.monotonic()

    def wait(self) -> httpx.Response:
        self.thread.join(timeout=DEFAULT_S)  # bounds a hung test only; the spec is asserted
        assert self.answer is not None, f"no answer in {DEFAULT_S:g} s"
        return self.answer


def leases(r: RedisServer, worker: Worker) -> int:
    """How many task leases `worker`'s main process holds (their value: host:pid)."""
    client = r.client()
    names = list(client.scan_iter(match=LEASES))
    owners = client.mget(names) if names else []
    return sum(1 for o in owners if o and o.decode().endswith(f":{worker.proc.pid}"))


def pids(worker: Worker) -> set[int]:
    """The worker's pool processes (started in its own session: the group id is its pid)."""
    group = worker.proc.pid
    found = set()
    for pid in os.listdir("/proc"):
        try:
            if pid.isdigit() and int(pid) != group and os.getpgid(int(pid)) == group:
                found.add(int(pid))
        except ProcessLookupError:
            continue
    return found


def pool_pids(worker: Worker, n: int) -> set[int]:
    found = pids(worker)
    assert len(found) == n, f"worker {worker.proc.pid}: pool {found}, not {n} processes"
    return found


def pool(r: RedisServer, worker: Worker, n: int = 1) -> set[int]:
    """Until `worker`'s n pool processes are ready (run_worker counts the whole cluster's
    heartbeat records, where a stopped worker's may linger a moment); their pids."""

    def ready() -> set[int]:
        mine = pids(worker)
        up = {p["pid"] for p in worker_processes(r) if p["state"] in ("ready", "busy")}
        return mine if len(mine) == n and mine <= up else set()

    return wait_until(ready, what=f"{n} ready pool processes of worker {worker.proc.pid}")


def renders_of(r: RedisServer, processes: set[int]) -> int:
    return sum(p["renders"] for p in worker_processes(r) if p["pid"] in processes)


def misses(api: LiveServer, key: str) -> int:
    count = 0
    for line in api.log().splitlines():
        try:
            entry = json.loads(line)
        except ValueError:
            continue
        count += entry.get("key") == key and entry.get("cache") == "miss"
    return count


def test_a_machine_killed_mid_render_costs_seconds_and_its_batch_finishes(env: Env) -> None:
    """The live machine (the spare) is up before the kill, so the figure is the failover's
    (detection, redelivery, render), not a cold start's."""
    from tests.batches.conftest import all_items, grid_batch, submit, wait_for

    r, api = env.redis, env.api
    before = requeued(api)
    with run_worker(
        r, env.tmp, concurrency=2, expect=2 + SPARE_N, test_render_delay_s=HELD_S
    ) as lost:
        pool(r, lost, 2)
        call = Call(api.url, unique_request(size=8))
        wait_until(lambda: leases(r, lost) == 1, what="the lost machine holding the request")
        with api.client() as http:
            batch = submit(http, grid_batch((2, 1, 2), size=8))
            wait_until(lambda: leases(r, lost) == 2, what="the lost machine holding a batch item")
            live = pool_pids(env.spare.worker, SPARE_N)
            done_before = renders_of(r, live)
            with env.spare.taking():
                os.killpg(lost.proc.pid, signal.SIGKILL)  # every process of the machine
                killed = time.monotonic()
                answer = call.wait()
                assert answer.status_code == 200, answer.text
                assert call.at - killed <= SPEC_S, f"answered {call.at - killed:.1f} s after"
                final = wait_for(http, batch["id"], timeout=120)
                items = all_items(http, batch["id"])
                # each of the 4 items and the request rendered once, all by the live machine
                assert renders_of(r, live) - done_before == 5
    assert final["status"] == "done", final
    assert len(items) == 4 and all(i["status"] == "done" for i in items), items
    assert requeued(api) - before == 2  # the request and the batch item, once each


def test_a_stopped_machine_s_task_is_redelivered_and_its_late_result_changes_nothing(
    env: Env,
) -> None:
    r, api = env.redis, env.api
    hold = env.tmp / f"release-{time.monotonic_ns()}"
    with run_worker(r, env.tmp, expect=1 + SPARE_N, test_render_hold_file=hold) as stopped:
        held = pool(r, stopped)
        call = Call(api.url, unique_request(size=8))
        wait_until(lambda: leases(r, stopped) == 1, what="the stopped machine holding the request")
        with env.spare.taking():
            os.killpg(stopped.proc.pid, signal.SIGSTOP)
            stopped_at = time.monotonic()
            try:
                answer = call.wait()
                assert answer.status_code == 200, answer.text
                assert call.at - stopped_at <= SPEC_S, f"redelivered {call.at - stopped_at:.1f} s"
                key = answer.headers["etag"].strip('"')
                entry = r.client().get(f"cubeprobe:result:{key}")
                assert entry is not None
            finally:
                os.killpg(stopped.proc.pid, signal.SIGCONT)
                hold.touch()
            # the stopped machine renders it late: it stores nothing and nobody hears of it
            wait_until(lambda: renders_of(r, held) == 1, what="the late render after SIGCONT")
            assert r.client().get(f"cubeprobe:result:{key}") == entry
            again = httpx.post(f"{api.url}/cubemap", json=call.body, timeout=60)
    assert again.status_code == 200 and again.headers["x-cache"] == "hit"
    assert again.content == answer.content
    assert misses(api, key) == 1


def test_a_long_render_on_a_live_machine_is_never_handed_on(env: Env) -> None:
    """The render lasts the replica's reaper grace and two seconds more, with the spare
    taking tasks (CUBEPROBE_TASK_LEASE_S=0.5 on the busy worker, eight renewals a grace):
    the spare gets nothing."""
    r, api = env.redis, env.api
    before = requeued(api)
    hold = env.tmp / f"release-{time.monotonic_ns()}"
    settings: dict[str, Any] = {"task_lease_s": 0.5, "test_render_delay_s": GRACE_S + 2}
    with run_worker(r, env.tmp, expect=1 + SPARE_N, test_render_hold_file=hold, **settings) as busy:
        busy_pids = pool(r, busy)
        call = Call(api.url, unique_request(size=8))
        wait_until(lambda: leases(r, busy) == 1, what="the busy machine holding the request")
        idle_pids = pool_pids(env.spare.worker, SPARE_N)
        idle_before = renders_of(r, idle_pids)
        with env.spare.taking():
            hold.touch()
            answer = call.wait()
            assert answer.status_code == 200, answer.text
            assert renders_of(r, busy_pids) == 1 and renders_of(r, idle_pids) == idle_before
    assert requeued(api) == before
