"""Batch settings: CUBEPROBE_BATCH_* variables, validated at start-up like ServiceSettings."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

GiB = 1 << 30


class BatchSettings(BaseSettings):
    """Each field is read from CUBEPROBE_<NAME>."""

    model_config = SettingsConfigDict(env_prefix="CUBEPROBE_", extra="ignore")

    batch_max_items: int = Field(
        10_000, ge=1, le=1_000_000, description="Most probes in one batch (422 beyond)."
    )
    batch_max_output_bytes: int = Field(
        32 * GiB,
        ge=1,
        description="Most uncompressed output bytes all items of one batch may ask for, "
        "estimated before rendering as for CUBEPROBE_MAX_OUTPUT_BYTES (422 beyond).",
    )
    batch_in_flight: int = Field(
        0,
        ge=0,
        le=1024,
        description="Batch items given to the workers at once, all batches together (0: two "
        "per worker: one rendering, one queued behind any interactive request).",
    )
    batch_item_attempts: int = Field(
        3, ge=1, le=20, description="Tries per item on 503-like failures (queue full, crash)."
    )
    batch_retry_delay_s: float = Field(
        1.0, gt=0, le=60, description="First wait before retrying an item; doubles each try."
    )
    batch_heartbeat_s: float = Field(
        15.0, gt=0, le=300, description="Seconds between SSE heartbeat comments."
    )
    batch_page_size: int = Field(
        100, ge=1, le=10_000, description="Items per page of GET /batches/{id} by default."
    )

    def in_flight(self, workers: int) -> int:
        # A queued batch job keeps its worker busy between renders; it waits behind interactive
        # jobs (one in every eight excepted, JobQueue), so those wait about one render.
        return self.batch_in_flight or 2 * max(1, workers)
