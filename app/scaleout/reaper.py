"""The replicas' side of failover: put back the tasks of a worker that died or stopped.

Every second each replica's refresher calls `Reaper.reap()`; one replica at a time runs it
(`cubeprobe:reaper`, SET NX PX: single flight across replicas). It reads kombu's `unacked`
index (the messages delivered to a worker and not acknowledged) and re-publishes each one
whose task lease (task_lease.py) is gone, once:

- a message seen leased before and now without a lease: its worker stopped renewing (dead,
  stopped, cut off), so it goes back at the first scan after the lease expired;
- a message never seen with a lease waits one lease length first (Redis's clock), the
  moment between a worker's pop and its first renewal.

A message goes back on the right end of its queue (taken next, as kombu's own restore does),
marked `redelivered` (the worker then counts the delivery, and MAX_DELIVERIES still stops a
request that kills every machine it reaches) and under a new delivery tag, so that a late
acknowledgement from the stopped worker cannot remove the new delivery's record. The check
(no lease, the same message still unacknowledged) and the move run in one Lua script, so a
message is never put back twice. Its result is idempotent: stored once under its cache key
(the shared tier does not overwrite an entry), and a replica answers each task id once.
"""

from __future__ import annotations

import json
import logging
import uuid
from typing import TYPE_CHECKING

from .celery_app import QUEUES
from .task_lease import TASK_LEASE, lease_ms

if TYPE_CHECKING:
    import redis.asyncio

log = logging.getLogger("cubeprobe.workers")

UNACKED = "unacked"  # kombu's Redis transport defaults (its unacked_key, unacked_index_key)
UNACKED_INDEX = "unacked_index"
SEEN = "cubeprobe:reaper:seen"  # delivery tag -> Redis time (ms) the reaper first saw it
LOCK = "cubeprobe:reaper:lock"

# KEYS: unacked index, seen. ARGV: lease prefix, grace (ms). The tags to put back.
_SCAN_LUA = """
local t = redis.call('TIME')
local now = tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
local grace = tonumber(ARGV[2])
local present, due = {}, {}
for _, tag in ipairs(redis.call('ZRANGE', KEYS[1], 0, -1)) do
  present[tag] = true
  local since = redis.call('HGET', KEYS[2], tag)
  if redis.call('EXISTS', ARGV[1] .. tag) == 1 then
    if not since or tonumber(since) > now - grace then
      redis.call('HSET', KEYS[2], tag, now - grace)
    end
  elseif not since then
    redis.call('HSET', KEYS[2], tag, now)
  elseif now - tonumber(since) >= grace then
    table.insert(due, tag)
  end
end
for _, tag in ipairs(redis.call('HKEYS', KEYS[2])) do
  if not present[tag] then redis.call('HDEL', KEYS[2], tag) end
end
return due
"""
# KEYS: unacked, unacked index, seen, queue. ARGV: tag, message as read, new message, lease.
_MOVE_LUA = """
if redis.call('EXISTS', ARGV[4]) == 1 then return 0 end
if redis.call('HGET', KEYS[1], ARGV[1]) ~= ARGV[2] then return 0 end
redis.call('HDEL', KEYS[1], ARGV[1])
redis.call('ZREM', KEYS[2], ARGV[1])
redis.call('HDEL', KEYS[3], ARGV[1])
redis.call('RPUSH', KEYS[4], ARGV[3])
return 1
"""


def redelivery(raw: bytes | str) -> tuple[str, str] | None:
    """(queue, the message to push) for kombu's unacked record `raw`; None if not ours."""
    message, _exchange, routing_key = json.loads(raw)
    if routing_key not in QUEUES:
        return None
    message.setdefault("headers", {})["redelivered"] = True  # as kombu's restore marks it
    properties = message["properties"]
    properties.setdefault("delivery_info", {})["redelivered"] = True
    properties["delivery_tag"] = str(uuid.uuid4())
    return routing_key, json.dumps(message)


class Reaper:
    def __init__(self, client: redis.asyncio.Redis, lease_s: float) -> None:
        self.client = client  # the broker's Redis
        self.grace_ms = lease_ms(lease_s)
        self.owner = uuid.uuid4().hex
        self._scan = client.register_script(_SCAN_LUA)
        self._move = client.register_script(_MOVE_LUA)
        self.requeued = 0

    async def reap(self, every_s: float) -> int:
        """One pass, unless another replica runs one (raises RedisError when Redis cannot
        be reached); how many tasks it put back."""
        if not await self.client.set(LOCK, self.owner, nx=True, px=max(1, int(every_s * 900))):
            return 0
        due = await self._scan(keys=[UNACKED_INDEX, SEEN], args=[TASK_LEASE, self.grace_ms])
        moved = 0
        for tag in due:
            name = tag.decode() if isinstance(tag, bytes) else str(tag)
            raw = await self.client.hget(UNACKED, name)
            target = redelivery(raw) if raw is not None else None
            if raw is None or target is None:
                continue
            queue, message = target
            keys = [UNACKED, UNACKED_INDEX, SEEN, queue]
            if await self._move(keys=keys, args=[name, raw, message, TASK_LEASE + name]):
                moved += 1
                log.warning("task lease %s expired: its worker is gone; task put back", name)
        self.requeued += moved
        return moved
