"""The Executor interface: what the service (and batch jobs) need from whatever runs renders.

The local default is `ProcessPool`; a distributed executor only has to provide these few
methods and raise these errors. Nothing here knows about HTTP.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol

from renderer.request import RenderRequest


class Priority(IntEnum):
    """Interactive requests are served before batch work (see JobQueue for the fair share)."""

    INTERACTIVE = 0
    BATCH = 1


@dataclass(frozen=True)
class RenderOutput:
    data: bytes
    render_ms: float  # GL work and readback in the worker
    encode_ms: float  # layout and container in the worker
    worker_pid: int


@dataclass(frozen=True)
class WorkerInfo:
    index: int
    state: str  # starting | ready | busy | failed | stopped
    pid: int | None
    renderer: str | None  # GL_RENDERER (GL_VERSION), once the context exists
    renders: int  # since this process started
    error: str | None = None


@dataclass(frozen=True)
class ExecutorStatus:
    workers: list[WorkerInfo]
    queued: dict[str, int]  # priority name -> jobs waiting
    capacity: dict[str, int]  # priority name -> most jobs that may wait
    counters: dict[str, int] = field(default_factory=dict)  # see ProcessPool.stats
    # services a remote executor depends on -> "up" | "down" (CeleryExecutor: the broker)
    dependencies: dict[str, str] = field(default_factory=dict)

    @property
    def ready(self) -> bool:
        """Some worker has a GL context and interactive work would be accepted."""
        has_gl = any(w.state in ("ready", "busy") for w in self.workers)
        return has_gl and self.queued["interactive"] < self.capacity["interactive"]


class ExecutorError(Exception):
    """A render did not produce a result; the subclasses say why."""


class QueueFull(ExecutorError):
    def __init__(self, retry_after_s: int) -> None:
        super().__init__("the render queue is full")
        self.retry_after_s = retry_after_s


class RenderTimeout(ExecutorError):
    """The render passed its deadline; its worker was killed and replaced."""


class WorkerCrashed(ExecutorError):
    """The worker died during the render (signal, OOM kill); a replacement is starting."""


class RendererUnavailable(ExecutorError):
    """No worker could create a GL context, or the executor is stopping."""


class BrokerUnavailable(RendererUnavailable):
    """The broker of remote workers (Redis) cannot be reached; renders resume when it is."""


class RenderFailed(ExecutorError):
    """The renderer raised an exception for this request (the worker lives on)."""


class SceneRefused(ExecutorError):
    """The request's glTF scene could not be used at render time (deleted since the request
    was checked, or refused by the importer): bad input, not a server failure."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


class Executor(Protocol):
    async def start(self) -> None: ...

    async def stop(self) -> None: ...

    async def render(
        self, req: RenderRequest, priority: Priority = Priority.INTERACTIVE, key: str | None = None
    ) -> RenderOutput:
        """Render a validated request; raises an ExecutorError subclass when it cannot.
        `key` is its cache key when the caller has it (else computed where needed)."""
        ...

    def promote(self, req: RenderRequest) -> bool:
        """Serve a queued batch render of `req` (the object given to `render`) as interactive
        from now on; False when it is not waiting (already running, or done)."""
        ...

    def status(self) -> ExecutorStatus: ...
