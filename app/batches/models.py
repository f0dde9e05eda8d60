"""Response bodies of the batch routes, for the API documentation (views.py builds them)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

_ID = "9f86d081884c7d659a2feaa0c55ad015"
_KEY = "3f1c2a9be0d4c6f8a7b5e3d1c9f0a2b4d6e8f0a1b3c5d7e9f1a3b5c7d9e1f3a5"

BatchStatus = Literal["queued", "running", "done", "failed", "cancelled"]
ItemStatus = Literal["pending", "running", "done", "failed", "cancelled"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BatchLinks(_Model):
    """A new batch (202) and where to follow it."""

    id: str = Field(description="Batch id.", examples=[_ID])
    total: int = Field(description="Probes in the batch.", examples=[12])
    status: BatchStatus = Field(description="Always 'queued' at first.", examples=["queued"])
    status_url: str = Field(description="GET: state and items.", examples=[f"/batches/{_ID}"])
    events_url: str = Field(
        description="GET: Server-Sent Events.", examples=[f"/batches/{_ID}/events"]
    )
    archive_url: str = Field(
        description="GET: ZIP of finished items.", examples=[f"/batches/{_ID}/archive"]
    )


class BatchItem(_Model):
    """One probe of a batch."""

    index: int = Field(description="Position in the batch (grid: x fastest).", examples=[7])
    name: str | None = Field(description="The probe's name, if it has one.", examples=["hall"])
    position: tuple[float, float, float] = Field(
        description="Probe centre.", examples=[(0.0, 1.5, 0.0)]
    )
    key: str = Field(description="Cache key of the item's request.", examples=[_KEY])
    url: str | None = Field(
        description="The stored file once done.", examples=[f"/cubemap/{_KEY}.png"]
    )
    status: ItemStatus = Field(description="Item state.", examples=["done"])
    error: str | None = Field(
        description="Why it failed (problem type and detail).", examples=[None]
    )
    bytes: int | None = Field(description="File size once done.", examples=[48213])


class BatchCounts(_Model):
    """A batch's state; also the `data` of every SSE event (with `item`)."""

    id: str = Field(description="Batch id.", examples=[_ID])
    status: BatchStatus = Field(description="Batch state.", examples=["running"])
    total: int = Field(description="Probes in the batch.", examples=[12])
    done: int = Field(description="Items stored.", examples=[5])
    failed: int = Field(description="Items that failed.", examples=[0])
    cancelled: int = Field(description="Items cancelled before they started.", examples=[0])
    running: int = Field(description="Items rendering now.", examples=[2])
    pending: int = Field(description="Items not started.", examples=[5])
    ended: bool = Field(description="Nothing will change any more.", examples=[False])


class BatchPage(BatchCounts):
    """GET /batches/{id}: the state and one page of items."""

    offset: int = Field(description="Index of the first item on this page.", examples=[0])
    limit: int = Field(description="Most items on this page.", examples=[100])
    next: str | None = Field(
        description="The next page, if any.", examples=[f"/batches/{_ID}?offset=100&limit=100"]
    )
    items: list[BatchItem] = Field(
        description="Items in index order.",
        examples=[
            [
                {
                    "index": 7,
                    "name": "hall",
                    "position": [0.0, 1.5, 0.0],
                    "key": _KEY,
                    "url": f"/cubemap/{_KEY}.png",
                    "status": "done",
                    "error": None,
                    "bytes": 48213,
                }
            ]
        ],
    )
