"""What the batch database (db.py) stores: its schema, and its rows as Python values (a batch's
counters and status, an item's outcome, what a runner needs to resume a batch)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

TERMINAL = ("done", "failed", "cancelled")

SCHEMA = """
CREATE TABLE IF NOT EXISTS batches (
    id TEXT PRIMARY KEY,
    created_at REAL NOT NULL,
    finished_at REAL,
    status TEXT NOT NULL,               -- queued | running | done | failed | cancelled
    total INTEGER NOT NULL,
    done INTEGER NOT NULL DEFAULT 0,
    failed INTEGER NOT NULL DEFAULT 0,
    cancelled INTEGER NOT NULL DEFAULT 0,
    running INTEGER NOT NULL DEFAULT 0,
    scene TEXT NOT NULL                 -- the scene JSON as submitted
);
CREATE TABLE IF NOT EXISTS items (
    batch_id TEXT NOT NULL REFERENCES batches(id) ON DELETE CASCADE,
    idx INTEGER NOT NULL,
    name TEXT,
    request TEXT NOT NULL,              -- the item's fields as submitted, without the scene
    key TEXT NOT NULL,
    meta TEXT NOT NULL,                 -- manifest fields
    status TEXT NOT NULL,               -- pending | running | done | failed | cancelled
    error TEXT,
    bytes INTEGER,
    PRIMARY KEY (batch_id, idx)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS items_by_status ON items (batch_id, status, idx);
"""

BATCH_COLS = "id, status, total, done, failed, cancelled, running, created_at, finished_at"
ITEM_COLS = "idx, name, key, meta, status, error, bytes"


@dataclass(frozen=True)
class BatchRow:
    id: str
    status: str
    total: int
    done: int
    failed: int
    cancelled: int
    running: int
    created_at: float
    finished_at: float | None

    @property
    def pending(self) -> int:
        return self.total - self.done - self.failed - self.cancelled - self.running

    @property
    def ended(self) -> bool:
        """Nothing will change any more: a final status and no item still rendering."""
        return self.status in TERMINAL and self.running == 0


@dataclass(frozen=True)
class ItemRow:
    index: int
    name: str | None
    key: str
    meta: dict[str, Any]
    status: str
    error: str | None
    bytes: int | None

    @property
    def extension(self) -> str:
        return str(self.meta["extension"])


@dataclass(frozen=True)
class Work:
    """What a runner needs to resume a batch: its scene and its pending items."""

    scene: dict[str, Any]
    items: list[tuple[int, dict[str, Any]]]  # (index, request fields)


def batch_row(row: Sequence[Any]) -> BatchRow:
    return BatchRow(*row)


def item_row(row: Sequence[Any]) -> ItemRow:
    idx, name, key, meta, status, error, nbytes = row
    return ItemRow(idx, name, key, json.loads(meta), status, error, nbytes)
