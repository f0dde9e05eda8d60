"""Shared result tier in Redis, between each replica's memory tier and its disk tier.

Entries use the disk tier's format (checksummed, so a torn or foreign value is a miss, never
a wrong file). The LRU is a sorted set scored by a Redis counter, kept with the byte total in
two Lua scripts so that every replica and worker updates it atomically; Redis's own
maxmemory policy would be per server, not per tier, and would also evict the broker's
queues. Every writer passes its own budget (CUBEPROBE_SHARED_CACHE_BYTES): set the same
value everywhere. Standalone Redis only (the scripts touch keys they compute).

Storage trouble never raises: a failure counts as an error and a miss, and the tier is then
skipped for a second so that a down Redis does not slow every lookup (`down` says so).
"""

from __future__ import annotations

import logging
import time
from typing import TYPE_CHECKING, Any

from .base import ResultStore, StoredResult, StoreStats, check_key
from .disk import decode_entry, encode_entry

if TYPE_CHECKING:
    import redis
    import redis.asyncio

log = logging.getLogger("cubeprobe.store")

PREFIX = "cubeprobe:result:"
_SIZES = "cubeprobe:result-sizes"  # hash: key -> entry bytes
_TOTAL = "cubeprobe:result-bytes"
_LRU = "cubeprobe:result-lru"  # sorted set: key -> last use (the counter below)
_CLOCK = "cubeprobe:result-clock"
_KEYS = (_SIZES, _TOTAL, _LRU, _CLOCK)
_SKIP_AFTER_ERROR_S = 1.0

# ARGV: key, entry, budget, prefix. Returns {evicted, total bytes, entries}. An entry
# already stored is kept (results are idempotent under their content key).
PUT_LUA = """
local key, blob, budget, prefix = ARGV[1], ARGV[2], tonumber(ARGV[3]), ARGV[4]
local size = string.len(blob)
if size > budget then return {0, tonumber(redis.call('GET', KEYS[2]) or 0), 0} end
if redis.call('EXISTS', prefix .. key) == 1 then  -- written once: a late or second put
  redis.call('ZADD', KEYS[3], redis.call('INCR', KEYS[4]), key)  -- only marks it used
  return {0, tonumber(redis.call('GET', KEYS[2]) or 0), redis.call('HLEN', KEYS[1])}
end
local old = redis.call('HGET', KEYS[1], key)
if old then redis.call('DECRBY', KEYS[2], old) end
redis.call('SET', prefix .. key, blob)
redis.call('HSET', KEYS[1], key, size)
local total = redis.call('INCRBY', KEYS[2], size)
redis.call('ZADD', KEYS[3], redis.call('INCR', KEYS[4]), key)
local evicted = 0
while total > budget do
  local victim = redis.call('ZPOPMIN', KEYS[3])
  if #victim == 0 then break end
  local vsize = tonumber(redis.call('HGET', KEYS[1], victim[1]) or 0)
  redis.call('HDEL', KEYS[1], victim[1])
  redis.call('DEL', prefix .. victim[1])
  total = redis.call('DECRBY', KEYS[2], vsize)
  evicted = evicted + 1
end
return {evicted, total, redis.call('HLEN', KEYS[1])}
"""

# ARGV: key, prefix. The entry, marked most recently used; nil when absent.
GET_LUA = """
local blob = redis.call('GET', ARGV[2] .. ARGV[1])
if blob then redis.call('ZADD', KEYS[3], 'XX', redis.call('INCR', KEYS[4]), ARGV[1]) end
return blob
"""

# ARGV: key, prefix. Forget an entry (a corrupt one).
DROP_LUA = """
local size = redis.call('HGET', KEYS[1], ARGV[1])
if size then redis.call('DECRBY', KEYS[2], size) end
redis.call('HDEL', KEYS[1], ARGV[1])
redis.call('ZREM', KEYS[3], ARGV[1])
return redis.call('DEL', ARGV[2] .. ARGV[1])
"""


class SharedTierWriter:
    """The worker's side: writes finished renders (synchronous redis-py)."""

    def __init__(self, client: redis.Redis, max_bytes: int) -> None:
        self.client = client
        self.max_bytes = max_bytes
        self._put = client.register_script(PUT_LUA)

    def put(self, key: str, result: StoredResult, pipe: Any = None) -> None:
        """Store `result` (queued on `pipe` when given: the caller executes it)."""
        args: list[Any] = [check_key(key), encode_entry(result), self.max_bytes, PREFIX]
        if pipe is None:
            self._put(keys=_KEYS, args=args)
        else:  # EVAL, not a registered script: a pipeline would first ask SCRIPT EXISTS
            pipe.eval(PUT_LUA, len(_KEYS), *_KEYS, *args)


class RedisTier(ResultStore):
    name = "shared"

    def __init__(self, client: redis.asyncio.Redis, max_bytes: int) -> None:
        self.client = client
        self.max_bytes = max_bytes
        self._stats = StoreStats()
        self._get = client.register_script(GET_LUA)
        self._put = client.register_script(PUT_LUA)
        self._drop = client.register_script(DROP_LUA)
        self._skip_until = 0.0
        # Keys a worker just wrote and this replica just read (-> entry length): the store's
        # write-through put of that same result only refreshes its LRU place, instead of
        # sending the bytes back to Redis.
        self._fresh: dict[str, int] = {}

    @property
    def down(self) -> bool:
        return time.monotonic() < self._skip_until

    def _error(self, op: str, exc: Exception) -> None:
        from redis.exceptions import ConnectionError, TimeoutError

        self._stats.errors += 1
        if isinstance(exc, ConnectionError | TimeoutError):  # not for a refused command
            self._skip_until = time.monotonic() + _SKIP_AFTER_ERROR_S
        if self._stats.errors <= 5 or self._stats.errors % 100 == 0:
            log.warning("shared cache %s failed (%s): %s", op, type(exc).__name__, exc)

    async def _call(self, op: str, script: Any, key: str, *args: Any) -> Any:
        from redis.exceptions import RedisError

        if self.down:
            self._stats.errors += 1
            return None
        try:
            return await script(keys=_KEYS, args=[check_key(key), *args])
        except RedisError as exc:
            self._error(op, exc)
            return None

    async def get(self, key: str) -> StoredResult | None:
        blob = await self._call("read", self._get, key, PREFIX)
        if blob is None:
            self._stats.misses += 1
            return None
        result = decode_entry(blob)
        if result is None:
            self._stats.corrupt += 1
            self._stats.misses += 1
            log.warning("shared cache entry %s is corrupt; deleted, will re-render", key)
            await self._call("delete", self._drop, key, PREFIX)
            return None
        self._stats.hits += 1
        return result

    async def get_fresh(self, key: str) -> StoredResult | None:
        """get() for a result a worker has just written; see `_fresh`."""
        result = await self.get(key)
        if result is not None:
            if len(self._fresh) > 1024:  # only ever a handful: a put follows at once
                self._fresh.clear()
            self._fresh[key] = len(result.data)
        return result

    async def put(self, key: str, result: StoredResult) -> None:
        if self._fresh.pop(key, None) == len(result.data):
            return  # the worker's write is already there and was just marked recently used
        reply = await self._call(
            "write", self._put, key, encode_entry(result), self.max_bytes, PREFIX
        )
        if reply is not None:
            evicted, total, entries = (int(v) for v in reply)
            self._stats.evictions += evicted
            self._stats.bytes, self._stats.entries = total, entries

    def stats(self) -> dict[str, StoreStats]:
        return {self.name: StoreStats(**vars(self._stats))}
