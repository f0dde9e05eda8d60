"""What a CeleryExecutor reports without I/O: whether the broker answers, the Redis queues'
depths and the live worker processes (their heartbeat keys), refreshed every second."""

from __future__ import annotations

import json
import logging
from collections import Counter
from typing import TYPE_CHECKING

from ..workers.base import ExecutorStatus, Priority, WorkerInfo
from .celery_app import QUEUES, REGISTRY

if TYPE_CHECKING:
    import redis.asyncio

log = logging.getLogger("cubeprobe.workers")


class ClusterHealth:
    def __init__(
        self, client: redis.asyncio.Redis, broker_url: str, capacity: dict[Priority, int]
    ) -> None:
        self.client = client
        self.broker_url = broker_url
        self.capacity = capacity
        self.broker_up = False
        self.sent: Counter[str] = Counter()  # tasks sent since the last refresh, per queue
        self.snapshot = ExecutorStatus(
            workers=[], queued={p.name.lower(): 0 for p in Priority},
            capacity={p.name.lower(): n for p, n in capacity.items()},
        )  # fmt: skip

    def depth(self, queue: str) -> int:
        """The depth Redis had at the last refresh plus what this replica sent since: a bound
        without a round trip per render (other replicas' sends show within a second)."""
        return self.snapshot.queued[queue] + self.sent[queue]

    def down(self, exc: BaseException) -> None:
        if self.broker_up:
            log.error("broker unreachable: %s", exc)
        self.broker_up = False

    async def refresh(self) -> None:
        from redis.exceptions import RedisError

        try:
            sent = Counter(self.sent)
            async with self.client.pipeline(transaction=False) as pipe:
                for name in QUEUES:
                    pipe.llen(name)
                queued = [int(n) for n in await pipe.execute()]
            self.sent -= sent  # those are in `queued` now (or already taken)
            names = [k async for k in self.client.scan_iter(match=REGISTRY + "*", count=1000)]
            infos = [json.loads(v) for v in await self.client.mget(names) if v] if names else []
        except (RedisError, OSError) as exc:
            self.down(exc)
            self.snapshot = ExecutorStatus([], self.snapshot.queued, self.snapshot.capacity)
            return
        if not self.broker_up:
            log.info("broker reachable at %s", redacted(self.broker_url))
        self.broker_up = True
        infos.sort(key=lambda i: (i["host"], i["pid"]))
        workers = [
            WorkerInfo(n, i["state"], i["pid"], i["renderer"], i["renders"], i.get("error"))
            for n, i in enumerate(infos)
        ]
        self.snapshot = ExecutorStatus(
            workers,
            {p.name.lower(): queued[int(p)] for p in Priority},
            {p.name.lower(): n for p, n in self.capacity.items()},
        )

    def status(self, counters: dict[str, int], local: ExecutorStatus | None) -> ExecutorStatus:
        """The snapshot, with the local pool's workers and counters when there is one."""
        snap = self.snapshot
        counters = dict(counters)
        deps = {"broker": "up" if self.broker_up else "down"}
        if local is None:
            return ExecutorStatus(snap.workers, snap.queued, snap.capacity, counters, deps)
        for name, n in local.counters.items():
            counters[name] = counters.get(name, 0) + n
        offset = len(snap.workers)
        workers = snap.workers + [
            WorkerInfo(offset + w.index, w.state, w.pid, w.renderer, w.renders, w.error)
            for w in local.workers
        ]
        # no remote workers are listed while the broker is down: the local ones then decide
        return ExecutorStatus(workers, snap.queued, snap.capacity, counters, deps)


def redacted(url: str) -> str:
    """The URL without its password, for logs and /readyz."""
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    if parts.password:
        netloc = f"{parts.username or ''}:***@{parts.hostname}"
        if parts.port:
            netloc += f":{parts.port}"
        return parts._replace(netloc=netloc).geturl()
    return url
