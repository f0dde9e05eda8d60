"""The worker's side of failover: a lease in Redis on every task its main process holds.

kombu's Redis transport keeps each delivered, unacknowledged message in the `unacked` hash
until the worker acknowledges it (late, after the render), and gives it back only after the
visibility timeout, which has to outlast any render. A whole machine that vanishes (kill -9
of every process, a pre-empted host) or stops (SIGSTOP, a partition) is noticed in seconds
instead: the worker's main process holds `cubeprobe:task-lease:<delivery tag>` on each task
it has received (reserved or rendering), renewed every quarter of CUBEPROBE_TASK_LEASE_S by
a thread. A dead or stopped process renews nothing, its leases expire, and the replicas'
reaper (reaper.py) puts those messages back on their queues.

The main process, not the pool process, renews: it does not render, so a long render (a GL
call that holds the GIL) never starves the renewal, and a render that hangs is the hard time
limit's to kill. Hand-written: Celery's own worker heartbeats (events) say which worker
is alive, not which unacknowledged message it holds, and kombu has no per-message lease.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import redis
    from celery import Celery

log = logging.getLogger("cubeprobe.worker")

TASK_LEASE = "cubeprobe:task-lease:"  # + a kombu delivery tag
MIN_LEASE_MS = 300


def lease_ms(lease_s: float) -> int:
    return max(MIN_LEASE_MS, int(lease_s * 1000))


class TaskLeases:
    """The renewal thread of one worker main process."""

    def __init__(self, client: redis.Redis, lease_s: float) -> None:
        self.client = client
        self.lease_ms = lease_ms(lease_s)
        self.period_s = self.lease_ms / 4000  # three renewals may fail before it expires
        self.owner = f"{socket.gethostname()}:{os.getpid()}"
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cubeprobe-leases", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def renew_now(self) -> None:
        """A task was received: lease it at once, from the thread (no round trip here)."""
        self._wake.set()

    def held(self) -> set[str]:
        """The delivery tags of every task this process has received and not finished."""
        from celery.worker import state

        for _ in range(5):  # the consumer's thread may change the sets meanwhile
            try:
                requests = [*state.reserved_requests, *state.active_requests]
                break
            except RuntimeError:
                continue
        else:
            return set()
        tags = set()
        for request in requests:
            tag = getattr(getattr(request, "message", None), "delivery_tag", None)
            if tag:
                tags.add(str(tag))
        return tags

    def renew(self) -> int:
        tags = self.held()
        if tags:
            with self.client.pipeline(transaction=False) as pipe:
                for tag in tags:
                    pipe.set(TASK_LEASE + tag, self.owner, px=self.lease_ms)
                pipe.execute()
        return len(tags)

    def _run(self) -> None:
        from redis.exceptions import RedisError

        while True:
            try:
                self.renew()
            except (RedisError, OSError) as exc:  # a later renewal may work; else it expires
                log.warning("could not renew task leases: %s", exc)
            self._wake.wait(self.period_s)
            self._wake.clear()


def install_leases(app: Celery, broker_url: str, lease_s: float) -> None:
    """Start the renewal thread in the worker's main process once its pool runs. It runs
    until the process ends: during a warm shutdown the tasks still rendering keep their
    leases."""
    from celery.signals import task_received, worker_ready

    leases: list[TaskLeases] = []

    @worker_ready.connect(weak=False)
    def _ready(**_: Any) -> None:
        import redis

        client = redis.Redis.from_url(broker_url, socket_connect_timeout=2, socket_timeout=5)
        leases.append(TaskLeases(client, lease_s))
        leases[0].start()

    @task_received.connect(weak=False)
    def _received(**_: Any) -> None:
        if leases:
            leases[0].renew_now()
