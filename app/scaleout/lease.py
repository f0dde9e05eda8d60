"""Single flight across replicas: a lease on the cache key in Redis.

The first replica to miss takes `cubeprobe:lease:<key>` (SET NX PX) and renews it every
third of its life while it renders; the others poll the lease, and once it is gone read the
result through their store (the shared tier has it: the holder stores before releasing).
A holder that failed leaves its error for its waiters under its token, so one failing
render answers all of them, as the local single flight does. A holder that died stops
renewing: its lease expires and a waiter takes it over. With Redis unreachable the replica
renders without a lease (the executor decides whether it can).

Hand-written: redis-py's Lock has no way to leave the holder's error for its waiters.
"""

from __future__ import annotations

import asyncio
import json
import logging
import uuid
from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING

from ..store import StoredResult
from ..store.redis_tier import PREFIX
from ..workers import (
    BrokerUnavailable,
    ExecutorError,
    QueueFull,
    RendererUnavailable,
    RenderFailed,
    RenderTimeout,
    WorkerCrashed,
)

if TYPE_CHECKING:
    import redis.asyncio

log = logging.getLogger("cubeprobe.lease")

LEASE = "cubeprobe:lease:"
_ERROR = "cubeprobe:lease-error:"
_ERROR_TTL_MS = 5000
_POLL_S = 0.005
_MAX_POLL_S = 0.05

# Compare-and-set on the holder's token: never extend or free somebody else's lease.
_RENEW_LUA = """
if redis.call('GET', KEYS[1]) == ARGV[1] then
  return redis.call('PEXPIRE', KEYS[1], ARGV[2])
end
return 0
"""
# One round trip for "take the lease, unless the result is already in the shared tier":
# 1: taken (nothing stored); 0: stored, not taken; else the current holder's token.
_ACQUIRE_LUA = """
if redis.call('EXISTS', KEYS[2]) == 1 then return 0 end
if redis.call('SET', KEYS[1], ARGV[1], 'NX', 'PX', ARGV[2]) then return 1 end
return redis.call('GET', KEYS[1]) or 0
"""
_RELEASE_LUA = """
if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end
return 0
"""
_ERRORS: dict[str, type[ExecutorError]] = {
    cls.__name__: cls
    for cls in (RenderFailed, RenderTimeout, WorkerCrashed, BrokerUnavailable, RendererUnavailable)
}

Lookup = Callable[[str], Awaitable[StoredResult | None]]
Render = Callable[[], Awaitable[tuple[StoredResult, bool]]]


class ReplicaFlights:
    def __init__(self, client: redis.asyncio.Redis, lease_s: float, retry_after_s: int) -> None:
        self.client = client
        self.lease_ms = max(100, int(lease_s * 1000))
        self.retry_after_s = retry_after_s
        self._renew = client.register_script(_RENEW_LUA)
        self._release = client.register_script(_RELEASE_LUA)
        self._acquire = client.register_script(_ACQUIRE_LUA)
        self._releasing: set[asyncio.Task[None]] = set()
        self.waited = 0  # renders this replica waited for on another one
        self.taken_over = 0  # leases found expired and taken
        self.unleased = 0  # renders run without a lease (Redis unreachable)

    async def run(self, key: str, lookup: Lookup, render: Render) -> tuple[StoredResult, bool]:
        """(result, rendered here): render under the lease, or the holder's result."""
        from redis.exceptions import RedisError

        token = uuid.uuid4().hex
        holder: str | None = None
        while True:
            try:
                state = await self._acquire(
                    keys=[LEASE + key, PREFIX + key], args=[token, self.lease_ms]
                )
            except RedisError as exc:
                self.unleased += 1
                log.warning("no lease for %s (%s): rendering without one", key[:16], exc)
                return await render()
            if state == 1:
                self.taken_over += holder is not None
                return await self._lead(key, token, render)
            if state != 0:  # another replica holds it: wait until it lets go
                holder = await self._wait(key)
                if holder is None:
                    continue  # released between our two reads: try again
                self.waited += 1
                error = await self._error_of(holder)
                if error is not None:
                    raise error
            found = await lookup(key)  # through the tiers: a hit is copied into memory
            if found is not None:
                return found, False
            # The holder died, or its result is gone already: take the lease over (after a
            # pause, should the shared tier be skipping reads after an error meanwhile).
            await asyncio.sleep(_POLL_S)

    async def _lead(self, key: str, token: str, render: Render) -> tuple[StoredResult, bool]:
        renewer = asyncio.ensure_future(self._keep(key, token))
        try:
            return await render()
        except ExecutorError as exc:
            await self._leave_error(token, exc)
            raise
        finally:
            renewer.cancel()
            # Not awaited: the answer need not wait for it; waiters see it a moment later.
            release = asyncio.ensure_future(self._free(key, token))
            self._releasing.add(release)
            release.add_done_callback(self._releasing.discard)

    async def _keep(self, key: str, token: str) -> None:
        from redis.exceptions import RedisError

        while True:
            await asyncio.sleep(self.lease_ms / 3000)
            try:
                await self._renew(keys=[LEASE + key], args=[token, self.lease_ms])
            except RedisError:
                pass  # a later renewal may work; meanwhile the lease may expire

    async def _free(self, key: str, token: str) -> None:
        from redis.exceptions import RedisError

        try:
            await self._release(keys=[LEASE + key], args=[token])
        except RedisError:
            pass  # it expires by itself

    async def _wait(self, key: str) -> str | None:
        """Poll until the lease is gone; the last holder's token (None if none was seen)."""
        from redis.exceptions import RedisError

        holder: str | None = None
        pause = _POLL_S
        while True:
            try:
                value = await self.client.get(LEASE + key)
            except RedisError as exc:
                raise BrokerUnavailable(f"the shared cache is unreachable ({exc})") from exc
            if value is None:
                return holder
            holder = value.decode() if isinstance(value, bytes) else str(value)
            await asyncio.sleep(pause)
            pause = min(pause * 1.5, _MAX_POLL_S)  # quick for short renders, light for long

    async def _leave_error(self, token: str, exc: ExecutorError) -> None:
        from redis.exceptions import RedisError

        name = "QueueFull" if isinstance(exc, QueueFull) else type(exc).__name__
        for cls in type(exc).__mro__:
            if cls.__name__ in _ERRORS:
                name = cls.__name__
                break
        text = json.dumps({"type": name, "message": str(exc)})
        try:
            await self.client.set(_ERROR + token, text, px=_ERROR_TTL_MS)
        except RedisError:
            pass

    async def _error_of(self, token: str) -> ExecutorError | None:
        from redis.exceptions import RedisError

        try:
            raw = await self.client.get(_ERROR + token)
        except RedisError:
            return None
        if raw is None:
            return None
        info = json.loads(raw)
        if info["type"] == "QueueFull":
            return QueueFull(self.retry_after_s)
        return _ERRORS.get(info["type"], RendererUnavailable)(info["message"])
