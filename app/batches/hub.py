"""Progress fan-out: the runner publishes, each SSE connection reads its own bounded queue.

Progress is cumulative (every event carries the counts), so a listener that falls behind
loses only intermediate events, never the last one: a full queue drops its oldest event.
"""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

_QUEUE_SIZE = 256


@dataclass(frozen=True)
class Event:
    name: str  # "progress" or "end"
    data: dict[str, Any]


class ProgressHub:
    def __init__(self) -> None:
        self._listeners: dict[str, set[asyncio.Queue[Event]]] = {}

    @contextmanager
    def subscribe(self, batch_id: str) -> Iterator[asyncio.Queue[Event]]:
        queue: asyncio.Queue[Event] = asyncio.Queue(_QUEUE_SIZE)
        self._listeners.setdefault(batch_id, set()).add(queue)
        try:
            yield queue
        finally:
            listeners = self._listeners.get(batch_id)
            if listeners is not None:
                listeners.discard(queue)
                if not listeners:
                    del self._listeners[batch_id]

    def publish(self, batch_id: str, event: Event) -> None:
        for queue in self._listeners.get(batch_id, ()):
            if queue.full():
                queue.get_nowait()
            queue.put_nowait(event)

    def listeners(self, batch_id: str) -> int:
        return len(self._listeners.get(batch_id, ()))
