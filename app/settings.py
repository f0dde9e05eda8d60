"""Service settings: every knob comes from a CUBEPROBE_* variable and is validated at start-up.

ServiceSettings extends the renderer's RenderLimits, so CUBEPROBE_MAX_SIZE and friends mean
the same thing to `cubeprobe render` and to the service.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import NoDecode, SettingsConfigDict

from renderer.limits import RenderLimits

MiB = 1 << 20


def default_workers() -> int:
    # Cores this process may run on (a container's cpuset), not the host's count.
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _split_list(value: Any) -> Any:
    # Accept a JSON list or a comma-separated string, the form people type in a shell.
    if isinstance(value, str):
        text = value.strip()
        if text.startswith("["):
            return json.loads(text)
        return [part.strip() for part in text.split(",") if part.strip()]
    return value


class ServiceSettings(RenderLimits):
    """Settings of `cubeprobe serve`; each field is read from CUBEPROBE_<NAME>."""

    model_config = SettingsConfigDict(env_prefix="CUBEPROBE_", extra="ignore")

    host: str = Field("127.0.0.1", description="Address uvicorn listens on.")
    port: int = Field(8000, ge=1, le=65535, description="TCP port uvicorn listens on.")
    workers: int = Field(
        default_factory=default_workers,
        ge=0,
        le=256,
        description="Render worker processes, each with its own GL context (default: cores; "
        "0: none, only with CUBEPROBE_BROKER_URL).",
    )
    queue_size: int = Field(
        16,
        ge=1,
        description="Interactive renders that may wait for a worker; more get 503 + Retry-After.",
    )
    batch_queue_size: int = Field(
        1024, ge=0, description="Batch renders that may wait (a separate queue; 0: no batch work)."
    )
    render_deadline_s: float = Field(
        60.0, gt=0, description="Longest one render may take; past it 504 and the worker dies."
    )
    recycle_after: int = Field(
        1000, ge=1, description="Renders after which a worker is replaced (bounds leaks)."
    )
    worker_start_timeout_s: float = Field(
        60.0, gt=0, description="Longest a new worker may take to create its GL context."
    )
    worker_start_method: Literal["spawn", "forkserver"] = Field(
        "spawn", description="multiprocessing start method; never 'fork' (GL and threads)."
    )
    retry_after_s: int = Field(
        2, ge=1, description="Seconds sent in Retry-After when the queue is full."
    )
    max_body_bytes: int = Field(
        32 * MiB, ge=1024, description="Largest request body; larger ones get 413."
    )
    max_inflight_body_bytes: int = Field(
        64 * MiB,
        ge=1024,
        description="Request body bytes being read and validated at once, all requests "
        "together; past it 503 + Retry-After (at least max_body_bytes).",
    )
    body_timeout_s: float = Field(
        60.0, gt=0, le=3600, description="Longest a client may take to send a body (408)."
    )
    header_timeout_s: float = Field(
        10.0, gt=0, le=600, description="Longest a new connection may take to send its headers."
    )
    keep_alive_s: int = Field(
        5, ge=1, le=600, description="Idle seconds before a keep-alive connection is closed."
    )
    max_connections: int = Field(
        1024, ge=1, description="Open connections (uvicorn's limit_concurrency); more get 503."
    )
    max_header_bytes: int = Field(
        64 * 1024, ge=1024, description="Largest request head (request line and headers)."
    )
    max_output_bytes: int = Field(
        512 * MiB, ge=1, description="Largest uncompressed output a request may ask for (422)."
    )
    data_dir: Path = Field(
        Path("data"), description="Directory of the disk cache (created when missing)."
    )
    memory_cache_bytes: int = Field(
        256 * MiB, ge=0, description="Bytes of results kept in memory (LRU); 0 disables."
    )
    disk_cache_bytes: int = Field(
        4096 * MiB, ge=0, description="Bytes of results kept on disk (LRU); 0 disables."
    )
    max_scene_bytes: int = Field(
        512 * MiB, ge=1024, description="Largest glTF upload (POST /scenes); larger get 413."
    )
    scene_store_bytes: int = Field(
        8192 * MiB,
        ge=1,
        description="Bytes of uploaded scenes kept under data_dir/scenes (LRU; scenes of "
        "unfinished batches are kept).",
    )
    worker_scene_cache_bytes: int = Field(
        1024 * MiB,
        ge=0,
        description="Bytes of imported scenes each worker keeps on its GPU (LRU); 0: none.",
    )
    max_image_bytes: int = Field(
        256 * MiB, ge=1024, description="Largest image upload (POST /images); larger get 413."
    )
    image_store_bytes: int = Field(
        4096 * MiB, ge=1, description="Bytes of uploaded images kept under data_dir/images (LRU)."
    )
    worker_image_cache_bytes: int = Field(
        1024 * MiB,
        ge=0,
        description="Bytes of decoded images each worker keeps on its GPU (LRU; 12 per pixel).",
    )
    scene_warmup: bool = Field(
        True,
        description="After POST /scenes, one idle local worker imports the scene, so its "
        "first probe finds it hot (within worker_scene_cache_bytes).",
    )
    scene_validate_timeout_s: float = Field(
        300.0, gt=0, description="Longest the validation of one upload may take (422 beyond)."
    )
    scene_validate_processes: int = Field(
        2,
        ge=1,
        le=64,
        description="Processes that validate uploads (each holds one file); two, so that one "
        "slow file does not hold up every other upload.",
    )
    api_keys: Annotated[list[SecretStr], NoDecode] = Field(
        default_factory=list,
        description="Bearer keys for POST and batch routes (comma-separated); empty: open.",
    )
    protect_reads: bool = Field(
        False, description="Also require a key to GET stored results (only with api_keys)."
    )
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Origins allowed by CORS (comma-separated); empty: same origin only.",
    )
    log_level: Literal["debug", "info", "warning", "error"] = Field(
        "info", description="Least severe log level written."
    )

    # Scale-out (README "Scale-out"); all unset: the embedded default, nothing imported.
    broker_url: str | None = Field(
        None, description="Celery broker (redis://...): renders go to `cubeprobe worker`s."
    )
    shared_cache_url: str | None = Field(
        None, description="Redis of the shared result tier and leases (default: the broker)."
    )
    shared_cache_bytes: int = Field(
        1024 * MiB, ge=1, description="Byte budget of the shared tier (LRU), on every replica."
    )
    lease_s: float = Field(
        10.0, gt=0, description="Lease on a key being rendered; renewed every third of it."
    )
    task_lease_s: float = Field(
        4.0,
        gt=0,
        description="Lease a worker holds on each task it has taken, renewed every quarter of "
        "it; a task whose lease expired (its machine died or stopped) is put back on its queue.",
    )
    input_ttl_s: float = Field(
        1800.0,
        gt=0,
        description="Life in the shared Redis of an uploaded scene or image staged for remote "
        "workers; refreshed by every render that uses it.",
    )

    @field_validator("broker_url", "shared_cache_url")
    @classmethod
    def _redis_url(cls, url: str | None) -> str | None:
        if url is not None and not url.startswith(("redis://", "rediss://", "unix://")):
            raise ValueError(f"{url!r} is not a redis:// URL")
        return url or None

    @field_validator("api_keys", "cors_origins", mode="before")
    @classmethod
    def _lists(cls, value: Any) -> Any:
        return _split_list(value)

    @field_validator("api_keys")
    @classmethod
    def _keys(cls, keys: list[SecretStr]) -> list[SecretStr]:
        for key in keys:
            if len(key.get_secret_value()) < 8:
                raise ValueError("each API key needs at least 8 characters")
        return keys

    @field_validator("cors_origins")
    @classmethod
    def _origins(cls, origins: list[str]) -> list[str]:
        for origin in origins:
            if origin != "*" and not origin.startswith(("http://", "https://")):
                raise ValueError(f"{origin!r} is not an origin like https://example.org")
        return [o.rstrip("/") for o in origins]

    @model_validator(mode="after")
    def _consistent(self) -> ServiceSettings:
        if self.protect_reads and not self.api_keys:
            raise ValueError("protect_reads needs api_keys")
        if self.max_inflight_body_bytes < self.max_body_bytes:
            raise ValueError("max_inflight_body_bytes must be at least max_body_bytes")
        if self.workers == 0 and not self.broker_url:
            raise ValueError("CUBEPROBE_WORKERS=0 needs CUBEPROBE_BROKER_URL (remote workers)")
        return self

    def render_limits(self) -> RenderLimits:
        """The renderer's limits as this service applies them."""
        return RenderLimits.model_validate(
            {name: getattr(self, name) for name in RenderLimits.model_fields}
        )


def setting_errors(exc: Exception) -> list[str]:
    """'CUBEPROBE_PORT: Input should be ...' lines for a settings ValidationError."""
    from pydantic import ValidationError

    if not isinstance(exc, ValidationError):
        return [str(exc)]
    lines = []
    for err in exc.errors():
        loc = [str(p) for p in err["loc"] if not isinstance(p, int)]
        name = f"CUBEPROBE_{loc[0].upper()}" if loc else "settings"
        lines.append(f"{name}: {err['msg']}")
    return lines
