"""Batch progress as clients see it, and a parser for the SSE stream that carries it.
Import-light (no FastAPI): app/client.py and the CLI use it."""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class BatchProgress:
    event: str  # "progress" or "end"
    status: str  # queued | running | done | failed | cancelled
    total: int
    done: int
    failed: int
    cancelled: int
    running: int
    ended: bool
    item: dict[str, Any] | None  # the item that just finished, if any

    @classmethod
    def from_event(cls, event: str, data: dict[str, Any]) -> BatchProgress:
        return cls(
            event=event,
            status=str(data["status"]),
            total=int(data["total"]),
            done=int(data["done"]),
            failed=int(data["failed"]),
            cancelled=int(data.get("cancelled", 0)),
            running=int(data.get("running", 0)),
            ended=bool(data.get("ended", event == "end")),
            item=data.get("item"),
        )

    @property
    def finished(self) -> int:
        """Items that will not change any more."""
        return self.done + self.failed + self.cancelled


def parse_sse(lines: Iterable[str]) -> Iterator[tuple[str, str]]:
    """(event, data) for each event in a text/event-stream (comments and retry skipped)."""
    event, data = "message", list[str]()
    for line in lines:
        if not line:
            if data:
                yield event, "\n".join(data)
            event, data = "message", list[str]()
            continue
        if line.startswith(":"):
            continue
        field, _, value = line.partition(":")
        value = value.removeprefix(" ")
        if field == "event":
            event = value
        elif field == "data":
            data.append(value)
    if data:
        yield event, "\n".join(data)


def progress_events(lines: Iterable[str]) -> Iterator[BatchProgress]:
    for event, data in parse_sse(lines):
        if event in ("progress", "end"):
            yield BatchProgress.from_event(event, json.loads(data))
