"""Single flight: concurrent calls for one key share one execution.

The work runs in its own task, and every caller (the first included) awaits it through
`asyncio.shield`, so a caller that goes away (client disconnect) cancels only its own wait,
never the work the others are waiting for. Failures reach every waiter of that flight and
are then forgotten: the next call starts afresh (errors are never cached).
"""

from __future__ import annotations

import asyncio
import functools
from collections.abc import Awaitable, Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class SingleFlight(Generic[T]):
    def __init__(self) -> None:
        self._flights: dict[str, asyncio.Task[T]] = {}
        self.shared = 0  # calls that joined a flight already in progress

    async def run(self, key: str, work: Callable[[], Awaitable[T]]) -> tuple[T, bool]:
        """(result, leader): leader is True for the call whose `work` ran."""
        task = self._flights.get(key)
        leader = task is None
        if task is None:
            task = asyncio.ensure_future(work())
            self._flights[key] = task
            task.add_done_callback(functools.partial(self._forget, key))
        else:
            self.shared += 1
        return await asyncio.shield(task), leader

    def _forget(self, key: str, task: asyncio.Task[T]) -> None:
        if self._flights.get(key) is task:
            del self._flights[key]
        if not task.cancelled():
            task.exception()  # mark retrieved: a flight whose waiters all left is not an error

    def running(self, key: str) -> bool:
        return key in self._flights

    def in_flight(self) -> int:
        return len(self._flights)
