"""Batch and item state in SQLite (`<data_dir>/batches.sqlite3`): the source of truth that
survives a kill -9.

Every call runs on the database's own thread (sqlite_thread.py), so transitions (claim,
finish, cancel) are atomic with respect to each other. Counters on the batch row change in
the same transaction as the item, so a status read is one row however large the batch. The
schema and the row types are in rows.py.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from .expand import Item
from .rows import (
    BATCH_COLS,
    ITEM_COLS,
    SCHEMA,
    TERMINAL,
    BatchRow,
    ItemRow,
    Work,
    batch_row,
    item_row,
)
from .sqlite_thread import SqliteThread

__all__ = ["TERMINAL", "BatchDB", "BatchRow", "ItemRow", "Work"]


class BatchDB(SqliteThread):
    """The batches and their items: reads, and the transitions of their states."""

    def __init__(self, path: Path) -> None:
        super().__init__(path, SCHEMA, "cubeprobe-batch-db")

    def _get(self, batch_id: str) -> BatchRow | None:
        row = self.conn.execute(
            f"SELECT {BATCH_COLS} FROM batches WHERE id = ?", (batch_id,)
        ).fetchone()
        return batch_row(row) if row else None

    # -- reads ---------------------------------------------------------------------------
    async def get(self, batch_id: str) -> BatchRow | None:
        return await self._call(self._get, batch_id)

    async def items(self, batch_id: str, offset: int, limit: int) -> list[ItemRow]:
        return await self._call(self._items, batch_id, offset, limit)

    def _items(self, batch_id: str, offset: int, limit: int) -> list[ItemRow]:
        rows = self.conn.execute(
            f"SELECT {ITEM_COLS} FROM items WHERE batch_id = ? AND idx >= ? ORDER BY idx LIMIT ?",
            (batch_id, offset, limit),
        )
        return [item_row(r) for r in rows]

    async def work(self, batch_id: str) -> Work:
        return await self._call(self._work, batch_id)

    def _work(self, batch_id: str) -> Work:
        scene = self._scene(batch_id)
        rows = self.conn.execute(
            "SELECT idx, request FROM items WHERE batch_id = ? AND status = 'pending' ORDER BY idx",
            (batch_id,),
        )
        return Work(scene, [(i, json.loads(r)) for i, r in rows])

    async def scene(self, batch_id: str) -> dict[str, Any]:
        return await self._call(self._scene, batch_id)

    def _scene(self, batch_id: str) -> dict[str, Any]:
        (scene,) = self.conn.execute(
            "SELECT scene FROM batches WHERE id = ?", (batch_id,)
        ).fetchone()
        return dict(json.loads(scene))

    async def item_fields(self, batch_id: str, index: int) -> dict[str, Any]:
        """An item's request fields as submitted (to render it again)."""
        return await self._call(self._item_fields, batch_id, index)

    def _item_fields(self, batch_id: str, index: int) -> dict[str, Any]:
        (fields,) = self.conn.execute(
            "SELECT request FROM items WHERE batch_id = ? AND idx = ?", (batch_id, index)
        ).fetchone()
        return dict(json.loads(fields))

    # -- transitions ---------------------------------------------------------------------
    async def create(
        self, batch_id: str, scene: dict[str, Any] | str, items: list[Item]
    ) -> BatchRow:
        """`scene` as submitted, or already as its JSON text."""
        return await self._call(self._create, batch_id, scene, items)

    def _create(self, batch_id: str, scene: dict[str, Any] | str, items: list[Item]) -> BatchRow:
        with self._tx() as conn:
            conn.execute(
                "INSERT INTO batches (id, created_at, status, total, scene) "
                "VALUES (?, ?, 'queued', ?, ?)",
                (
                    batch_id,
                    time.time(),
                    len(items),
                    scene if isinstance(scene, str) else json.dumps(scene),
                ),
            )
            conn.executemany(
                "INSERT INTO items (batch_id, idx, name, request, key, meta, status) "
                "VALUES (?, ?, ?, ?, ?, ?, 'pending')",
                (
                    (
                        batch_id,
                        it.index,
                        it.name,
                        json.dumps(it.request),
                        it.key,
                        json.dumps(it.meta),
                    )
                    for it in items
                ),
            )
        row = self._get(batch_id)
        assert row is not None
        return row

    async def recover(self) -> list[str]:
        """After a restart: items left 'running' go back to pending (or to cancelled in a
        cancelled batch). Returns the ids of unfinished batches, oldest first."""
        return await self._call(self._recover)

    def _recover(self) -> list[str]:
        with self._tx() as conn:
            conn.execute(
                "UPDATE items SET status = 'pending' WHERE status = 'running' AND batch_id IN "
                "(SELECT id FROM batches WHERE status IN ('queued', 'running'))"
            )
            for (batch_id,) in conn.execute(
                "SELECT id FROM batches WHERE status = 'cancelled' AND running > 0"
            ).fetchall():
                n = conn.execute(
                    "UPDATE items SET status = 'cancelled' "
                    "WHERE batch_id = ? AND status = 'running'",
                    (batch_id,),
                ).rowcount
                conn.execute(
                    "UPDATE batches SET cancelled = cancelled + ? WHERE id = ?", (n, batch_id)
                )
            conn.execute("UPDATE batches SET running = 0 WHERE running != 0")
            rows = conn.execute(
                "SELECT id FROM batches WHERE status IN ('queued', 'running') ORDER BY created_at"
            ).fetchall()
        return [r[0] for r in rows]

    async def start(self, batch_id: str) -> BatchRow | None:
        """queued -> running; the row as it is after."""
        return await self._call(self._start, batch_id)

    def _start(self, batch_id: str) -> BatchRow | None:
        with self._tx() as conn:
            conn.execute(
                "UPDATE batches SET status = 'running' WHERE id = ? AND status = 'queued'",
                (batch_id,),
            )
        return self._get(batch_id)

    async def claim(self, batch_id: str, index: int) -> bool:
        """pending -> running; False when the item is no longer pending (cancelled)."""
        return await self._call(self._claim, batch_id, index)

    def _claim(self, batch_id: str, index: int) -> bool:
        with self._tx() as conn:
            n = conn.execute(
                "UPDATE items SET status = 'running' "
                "WHERE batch_id = ? AND idx = ? AND status = 'pending'",
                (batch_id, index),
            ).rowcount
            if n:
                conn.execute("UPDATE batches SET running = running + 1 WHERE id = ?", (batch_id,))
        return bool(n)

    async def finish(
        self,
        batch_id: str,
        index: int,
        status: str,
        error: str | None = None,
        nbytes: int | None = None,
        key: str | None = None,
    ) -> tuple[BatchRow, ItemRow] | None:
        """pending or running -> done | failed; None when the item had already left those
        states (cancelled meanwhile). `key` replaces the stored key (conventions changed)."""
        return await self._call(self._finish, batch_id, index, status, error, nbytes, key)

    def _finish(
        self,
        batch_id: str,
        index: int,
        status: str,
        error: str | None,
        nbytes: int | None,
        key: str | None,
    ) -> tuple[BatchRow, ItemRow] | None:
        assert status in ("done", "failed")
        with self._tx() as conn:
            row = conn.execute(
                "SELECT status FROM items WHERE batch_id = ? AND idx = ?", (batch_id, index)
            ).fetchone()
            if row is None or row[0] not in ("pending", "running"):
                return None
            conn.execute(
                "UPDATE items SET status = ?, error = ?, bytes = ?, key = COALESCE(?, key) "
                "WHERE batch_id = ? AND idx = ?",
                (status, error, nbytes, key, batch_id, index),
            )
            was_running = 1 if row[0] == "running" else 0
            conn.execute(
                f"UPDATE batches SET {status} = {status} + 1, running = running - ? WHERE id = ?",
                (was_running, batch_id),
            )
            item = conn.execute(
                f"SELECT {ITEM_COLS} FROM items WHERE batch_id = ? AND idx = ?",
                (batch_id, index),
            ).fetchone()
        batch = self._get(batch_id)
        assert batch is not None
        return batch, item_row(item)

    async def cancel(self, batch_id: str) -> BatchRow | None:
        """Pending items -> cancelled, the batch -> cancelled (unless it had ended)."""
        return await self._call(self._cancel, batch_id)

    def _cancel(self, batch_id: str) -> BatchRow | None:
        with self._tx() as conn:
            row = self._get(batch_id)
            if row is None or row.status in TERMINAL:
                return row
            n = conn.execute(
                "UPDATE items SET status = 'cancelled' WHERE batch_id = ? AND status = 'pending'",
                (batch_id,),
            ).rowcount
            conn.execute(
                "UPDATE batches SET status = 'cancelled', cancelled = cancelled + ?, "
                "finished_at = ? WHERE id = ?",
                (n, time.time(), batch_id),
            )
        return self._get(batch_id)

    async def fail_unfinished(self, batch_id: str, error: str) -> BatchRow | None:
        """Pending or running items -> failed with `error`; the batch -> failed. For a runner
        that stopped on an unexpected error, so the batch still ends."""
        return await self._call(self._fail_unfinished, batch_id, error)

    def _fail_unfinished(self, batch_id: str, error: str) -> BatchRow | None:
        with self._tx() as conn:
            row = self._get(batch_id)
            if row is None or row.status in TERMINAL:
                return row
            n = conn.execute(
                "UPDATE items SET status = 'failed', error = ? WHERE batch_id = ? "
                "AND status IN ('pending', 'running')",
                (error, batch_id),
            ).rowcount
            conn.execute(
                "UPDATE batches SET status = 'failed', failed = failed + ?, "
                "running = 0, finished_at = ? WHERE id = ?",
                (n, time.time(), batch_id),
            )
        return self._get(batch_id)

    async def close_batch(self, batch_id: str) -> BatchRow | None:
        """Once no item is pending or running: done (or failed when an item failed)."""
        return await self._call(self._close_batch, batch_id)

    def _close_batch(self, batch_id: str) -> BatchRow | None:
        with self._tx() as conn:
            row = self._get(batch_id)
            if row is None or row.status in TERMINAL or row.pending or row.running:
                return row
            conn.execute(
                "UPDATE batches SET status = ?, finished_at = ? WHERE id = ?",
                ("failed" if row.failed else "done", time.time(), batch_id),
            )
        return self._get(batch_id)
