"""Response bodies of the HTTP API (the request body is renderer.request.RenderRequest)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

_GL = "llvmpipe (LLVM 15.0.6, 256 bits) (4.5 (Core Profile) Mesa 22.3.6)"
_KEY_EXAMPLE = "3f1c2a9be0d4c6f8a7b5e3d1c9f0a2b4d6e8f0a1b3c5d7e9f1a3b5c7d9e1f3a5"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FieldError(_Model):
    """One validation failure, located by a field path."""

    field: str = Field(
        description="Path of the offending field.", examples=["scene.objects[3].radius"]
    )
    message: str = Field(
        description="What is wrong with it.", examples=["Input should be greater than 0"]
    )


class Problem(_Model):
    """RFC 9457 problem details; every 4xx and 5xx answer has this body."""

    type: str = Field(
        description="URI naming the kind of problem.",
        examples=["urn:cubeprobe:problem:invalid-request"],
    )
    title: str = Field(
        description="Short summary of the kind of problem.", examples=["Invalid request"]
    )
    status: int = Field(description="The HTTP status code.", examples=[422])
    detail: str = Field(
        description="What went wrong with this request; names the offending field if any.",
        examples=["scene.objects[3].radius: Input should be greater than 0"],
    )
    instance: str = Field(description="Path of the request that failed.", examples=["/cubemap"])
    errors: list[FieldError] | None = Field(
        None,
        description="Every validation failure (422 only; at most 50).",
        examples=[[{"field": "size", "message": "must be at most 2048"}]],
    )


class RenderInfo(_Model):
    """A rendered probe: where it is stored and what it is (POST with Accept: application/json)."""

    key: str = Field(
        description="Cache key: sha256 of the canonical request.", examples=[_KEY_EXAMPLE]
    )
    url: str = Field(
        description="Path of the stored file, for a later GET.",
        examples=[f"/cubemap/{_KEY_EXAMPLE}.png"],
    )
    etag: str = Field(description="Strong ETag of the file.", examples=[f'"{_KEY_EXAMPLE}"'])
    bytes: int = Field(description="Size of the file.", examples=[202937])
    content_type: str = Field(description="Media type of the file.", examples=["image/png"])
    extension: str = Field(
        description="File name extension: png, ktx2, dds, zip or json.", examples=["png"]
    )
    cache: Literal["hit", "miss"] = Field(
        description="'miss' when this request rendered, 'hit' when it was stored or rendering.",
        examples=["miss"],
    )
    render_ms: float = Field(
        description="GL time of the render that made the file.", examples=[61.2]
    )
    encode_ms: float = Field(description="Layout and encode time of that render.", examples=[18.4])
    size: int = Field(description="Face edge in texels.", examples=[256])
    seam: Literal["fov", "none"] = Field(description="Seam mode of the faces.", examples=["fov"])
    format: Literal["png", "ktx2", "dds", "sh"] = Field(
        description="Output container.", examples=["png"]
    )
    layout: str = Field(description="Face arrangement (PNG).", examples=["cross-horizontal"])
    pixel: Literal["rgba8", "rgba16f", "bc7", "bc6h", "astc-4x4"] = Field(
        description="Texel format.", examples=["rgba8"]
    )


class Health(_Model):
    """The process is alive (never waits for renders)."""

    status: Literal["ok"] = Field(
        description="Always 'ok' when the process answers.", examples=["ok"]
    )


class WorkerState(_Model):
    """One render worker process."""

    index: int = Field(description="Slot number.", examples=[0])
    state: Literal["starting", "ready", "busy", "failed", "stopped"] = Field(
        description="Lifecycle state of the slot's process.", examples=["ready"]
    )
    pid: int | None = Field(description="Process id, when started.", examples=[4242])
    renderer: str | None = Field(
        description="GL_RENDERER and GL_VERSION of its context.",
        examples=[_GL],
    )
    renders: int = Field(description="Renders done by this process.", examples=[12])
    error: str | None = Field(
        description="Why the last start failed, when it did.", examples=[None]
    )


class QueueState(_Model):
    """Renders waiting for a worker, by priority."""

    interactive: int = Field(description="Waiting interactive renders.", examples=[0])
    batch: int = Field(description="Waiting batch renders.", examples=[0])
    interactive_capacity: int = Field(
        description="Most interactive renders that may wait.", examples=[16]
    )
    batch_capacity: int = Field(description="Most batch renders that may wait.", examples=[1024])


class Readiness(_Model):
    """Whether renders can be accepted now: a worker has a GL context and the queue has room."""

    status: Literal["ready", "not ready"] = Field(description="Summary.", examples=["ready"])
    renderer: str | None = Field(
        description="GL renderer string of the first ready worker (llvmpipe or a GPU).",
        examples=[_GL],
    )
    workers: list[WorkerState] = Field(
        description="Every worker slot.",
        examples=[[{"index": 0, "state": "ready", "pid": 4242, "renderer": _GL, "renders": 12}]],
    )
    dependencies: dict[str, str] | None = Field(
        None,
        description="Only with scale-out settings: `broker` and `shared_cache`, each `up` or "
        "`down` (docs/scaleout.md).",
        examples=[{"broker": "up", "shared_cache": "up"}],
    )
    queue: QueueState = Field(
        description="Queue depth and capacity.",
        examples=[
            {"interactive": 0, "batch": 0, "interactive_capacity": 16, "batch_capacity": 1024}
        ],
    )
