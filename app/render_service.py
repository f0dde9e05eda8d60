"""cache key -> store -> (single flight) render -> store: the part of the pipeline between a
validated request and a response. Routes and batch jobs both call `get_or_render`.

A batch job does: `await service.get_or_render(req, priority=Priority.BATCH)`; it shares the
cache and the single flight with interactive requests, and its renders queue behind theirs.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from renderer.cache_key import cache_key
from renderer.request import RenderRequest

from .respond import rendered_result
from .singleflight import SingleFlight
from .store import ResultStore, StoredResult
from .workers import Executor, Priority

if TYPE_CHECKING:
    from .scaleout.lease import ReplicaFlights

log = logging.getLogger("cubeprobe.service")

CacheStatus = Literal["hit", "miss"]


@dataclass
class _Flight:
    """The request a flight renders and the most urgent priority among its callers."""

    req: RenderRequest
    priority: Priority
    queued: bool = False


@dataclass(frozen=True)
class Outcome:
    key: str
    result: StoredResult
    cache: CacheStatus  # "miss" only for the one call whose request rendered


class RenderService:
    def __init__(
        self, executor: Executor, store: ResultStore, replicas: ReplicaFlights | None = None
    ) -> None:
        self.executor = executor
        self.store = store
        self.replicas = replicas  # single flight across API replicas (app/scaleout/lease.py)
        self.flights: SingleFlight[tuple[StoredResult, bool]] = SingleFlight()
        self._flights: dict[str, _Flight] = {}
        self.hits = 0
        self.misses = 0

    async def lookup(self, key: str) -> StoredResult | None:
        """The stored result, or None; a failing store counts as a miss, never an error."""
        try:
            return await self.store.get(key)
        except Exception:
            log.exception("result store lookup failed; treating as a miss")
            return None

    async def get_or_render(
        self,
        req: RenderRequest,
        key: str | None = None,
        priority: Priority = Priority.INTERACTIVE,
    ) -> Outcome:
        key = key or cache_key(req)
        found = await self.lookup(key)
        if found is not None:
            self.hits += 1
            return Outcome(key, found, "hit")
        # No await between this check and `run`: the flight and its record appear together.
        if not self.flights.running(key):
            self._flights[key] = _Flight(req, priority)
        else:
            self._join(key, priority)
        (result, rendered), leader = await self.flights.run(
            key, lambda: self._render_and_store(req, key)
        )
        if leader and rendered:
            self.misses += 1
            return Outcome(key, result, "miss")
        self.hits += 1
        return Outcome(key, result, "hit")

    def _join(self, key: str, priority: Priority) -> None:
        """An interactive caller joining a batch item's flight must not wait at batch
        priority: the flight's queued job moves to the interactive queue."""
        flight = self._flights.get(key)
        if flight is None or priority >= flight.priority:
            return
        if not flight.queued:
            flight.priority = priority  # the job will be queued at this priority
        elif self.executor.promote(flight.req):
            flight.priority = priority
            log.info("batch render %s promoted to interactive", key[:16])
        # else it is running, or a worker slot holds it and may queue it again: a later
        # joiner tries again.

    async def _render_and_store(self, req: RenderRequest, key: str) -> tuple[StoredResult, bool]:
        try:
            return await self._render_and_store_once(req, key)
        finally:
            self._flights.pop(key, None)

    async def _render_and_store_once(
        self, req: RenderRequest, key: str
    ) -> tuple[StoredResult, bool]:
        if self.replicas is not None:  # it looks again once it holds the key's lease
            return await self.replicas.run(key, self.lookup, lambda: self._render_now(req, key))
        # A flight for this key may have finished while our first lookup was on disk.
        found = await self.lookup(key)
        if found is not None:
            return found, False
        return await self._render_now(req, key)

    async def _render_now(self, req: RenderRequest, key: str) -> tuple[StoredResult, bool]:
        flight = self._flights[key]
        flight.queued = True  # from here on a joiner promotes the queued job instead
        out = await self.executor.render(req, flight.priority, key)  # errors propagate
        result = rendered_result(req, key, out.data, out.render_ms, out.encode_ms)
        try:
            await self.store.put(key, result)
        except Exception:
            log.exception("result store write failed; serving the render uncached")
        return result, True
