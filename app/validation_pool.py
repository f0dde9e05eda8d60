"""Big request bodies are parsed, validated and keyed in other processes, so the event loop
(and /healthz) never waits on the GIL for them.

A child parses the body once and answers the cache key and a *summary*: the request with an
empty scene that remembers the body. The summary is small to send back (a 26 MiB mesh as a
pickled model cost ~0.7 s each way); the render worker rebuilds the full request from the
body (`renderer.request.RenderRequest.full`), in its own process.
"""

from __future__ import annotations

import asyncio
import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

from renderer.cache_key import cache_key
from renderer.limits import RenderLimits
from renderer.request import ImageBackground, RenderRequest, parse_json
from renderer.validate import validate_request

from .workers.orphans import helper_process_init

# A child holds a parsed body's objects until it returns; replacing children now and then
# hands their memory back to the system (CPython keeps freed arenas).
_TASKS_PER_CHILD = 4


def encode_failure(exc: ValueError) -> tuple[str, Any]:
    """A child's failure as plain data: pydantic's ValidationError does not pickle."""
    if isinstance(exc, ValidationError):
        errors = [
            {"type": e["type"], "loc": e["loc"], "msg": e["msg"]}
            for e in exc.errors(include_url=False)
        ]
        return "invalid", (exc.title, errors)
    return "malformed", str(exc)


def summarize(body: bytes, limits: RenderLimits) -> tuple[str, Any]:
    """In the child: ("ok", (summary, key)), ("invalid", errors) or ("malformed", message)."""
    try:
        req = validate_request(parse_json(body), limits)
    except ValueError as exc:
        return encode_failure(exc)
    return "ok", (summary_of(req, body), cache_key(req))


def summary_of(req: RenderRequest, body: bytes) -> RenderRequest:
    """`req.summary(body)` that also keeps an image background (a few fields): the route
    checks the image is stored, and a remote replica stages it for its workers, as for a
    small body; `full()` replaces the whole scene from the body anyway."""
    out = req.summary(body)
    if isinstance(req.scene.background, ImageBackground):
        scene = out.scene.model_copy(update={"background": req.scene.background})
        out = out.model_copy(update={"scene": scene})
    return out


def rebuild_error(value: tuple[str, list[dict[str, Any]]]) -> ValidationError:
    title, errors = value
    details = [
        InitErrorDetails(type=PydanticCustomError(e["type"], e["msg"]), loc=e["loc"], input=None)
        for e in errors
    ]
    return ValidationError.from_exception_data(title, details)


class ValidationPool:
    """A lazily started ProcessPoolExecutor (spawn: the server has threads and GL contexts)."""

    def __init__(self, processes: int) -> None:
        self.processes = processes
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.processes,
                mp_context=multiprocessing.get_context("spawn"),
                max_tasks_per_child=_TASKS_PER_CHILD,
                initializer=helper_process_init,
            )
        return self._pool

    async def run(self, fn: Callable[..., tuple[str, Any]], *args: Any) -> tuple[str, Any]:
        """fn(*args) in a child; fn is a module-level function answering (status, value)."""
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(self._executor(), fn, *args)

    def stop(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
