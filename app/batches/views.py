"""JSON shapes of batches and items, shared by GET /batches/{id} and the SSE events."""

from __future__ import annotations

from typing import Any

from .db import BatchRow, ItemRow


def urls(batch_id: str) -> dict[str, str]:
    base = f"/batches/{batch_id}"
    return {
        "status_url": base,
        "events_url": f"{base}/events",
        "archive_url": f"{base}/archive",
    }


def counts(batch: BatchRow) -> dict[str, Any]:
    return {
        "id": batch.id,
        "status": batch.status,
        "total": batch.total,
        "done": batch.done,
        "failed": batch.failed,
        "cancelled": batch.cancelled,
        "running": batch.running,
        "pending": batch.pending,
        "ended": batch.ended,
    }


def item(row: ItemRow) -> dict[str, Any]:
    return {
        "index": row.index,
        "name": row.name,
        "position": row.meta["position"],
        "key": row.key,
        "url": f"/cubemap/{row.key}.{row.extension}" if row.status == "done" else None,
        "status": row.status,
        "error": row.error,
        "bytes": row.bytes,
    }


def progress(batch: BatchRow, row: ItemRow | None) -> dict[str, Any]:
    return {**counts(batch), "item": item(row) if row is not None else None}
