"""GET /batches/{id}/events: Server-Sent Events until the batch ends.

The stream opens with the current state (`event: progress`, `item` null), then one progress
event per finished item, heartbeat comments while nothing happens, and a final `event: end`.
A client that reconnects simply gets the current state again: events carry totals, not
deltas, so nothing is lost by missing some.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator, Awaitable, Callable

from . import views
from .db import BatchRow
from .hub import Event, ProgressHub

RETRY_MS = 2000  # how long a browser's EventSource waits before reconnecting


def encode(event: Event) -> bytes:
    data = json.dumps(event.data, separators=(",", ":"))
    return f"event: {event.name}\ndata: {data}\n\n".encode()


async def event_stream(
    hub: ProgressHub,
    batch_id: str,
    current: Callable[[], Awaitable[BatchRow | None]],
    heartbeat_s: float,
) -> AsyncIterator[bytes]:
    # Subscribe before reading the state, so nothing finishing in between is missed.
    with hub.subscribe(batch_id) as queue:
        row = await current()
        if row is None:
            return
        yield f"retry: {RETRY_MS}\n\n".encode()
        yield encode(Event("progress", views.progress(row, None)))
        if row.ended:
            yield encode(Event("end", views.progress(row, None)))
            return
        while True:
            try:
                event = await asyncio.wait_for(queue.get(), heartbeat_s)
            except TimeoutError:
                yield b": heartbeat\n\n"
                continue
            yield encode(event)
            if event.name == "end":
                return
