"""Validate an uploaded file with `renderer.gltf.inspect_gltf` in a child process.

A process, not a thread: the import is Python and numpy work that holds the GIL for as long
as a big file takes, and a hostile file that exhausts memory or crashes a decoder must kill
a child, not the service. The child reads the file from its path (no copy through a pipe).
A child that dies or overruns its deadline is replaced, and the upload gets a 422: the file
is what broke it.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
import threading
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from renderer.gltf.model import GltfError
from renderer.limits import RenderLimits

from ..workers.orphans import helper_process_init

log = logging.getLogger("cubeprobe.scenes")


def inspect_file(path: str, limits: RenderLimits) -> tuple[str, Any, Any]:
    """In the child: ("ok", SceneInfo fields, None) or ("error", json path, message).
    Plain tuples cross the pipe: GltfError's constructor does not survive pickling."""
    from dataclasses import asdict

    from renderer.gltf import inspect_gltf

    data = Path(path).read_bytes()
    try:
        info = inspect_gltf(data, limits=limits)
    except GltfError as exc:
        return "error", exc.path, exc.message
    except MemoryError:
        return "error", "body", "the file needs more memory to read than is allowed"
    except Exception as exc:  # an importer bug a hostile file found: still the file's 422
        return "bug", "body", f"{type(exc).__name__}: {exc}"
    return "ok", asdict(info), None


def warm_up() -> None:
    """In the child: import the reader now, so the first upload does not pay for it."""
    import renderer.gltf  # noqa: F401


class SceneInspector:
    """A small process pool; `inspect(path)` answers SceneInfo fields or raises GltfError.

    `check`, `warm` and `error` replace the glTF reader, for other uploads (app/images/):
    `check(path, limits)` runs in the child and answers the same tuples; `error(field,
    message)` is the exception a refused file raises."""

    def __init__(
        self,
        limits: Any,
        processes: int,
        timeout_s: float,
        check: Callable[[str, Any], tuple[str, Any, Any]] = inspect_file,
        warm: Callable[[], None] = warm_up,
        error: Callable[[str, str], Exception] = GltfError,
    ) -> None:
        self.limits = limits
        self.processes = processes
        self.timeout_s = timeout_s
        self.check, self.warm, self.error = check, warm, error
        self._pool: ProcessPoolExecutor | None = None
        self._lock = threading.Lock()
        # One upload per process at a time, so the deadline runs from when its validation
        # starts, not from when it joined the queue behind others.
        self._turns = asyncio.Semaphore(processes)

    def _executor(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(
                    max_workers=self.processes,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=helper_process_init,
                )
            return self._pool

    def _discard(self, pool: ProcessPoolExecutor) -> None:
        with self._lock:
            if self._pool is pool:
                self._pool = None
        # Kill the children: a stuck validation would otherwise run on.
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        self.start()  # the next upload finds a validator ready

    def start(self) -> None:
        """Start the validator processes in the background (spawning and importing numpy
        and the reader takes seconds); an upload would otherwise wait for one. The pool
        spawns a process for each task that finds none idle: one warm-up task each."""
        pool = self._executor()
        for _ in range(self.processes):
            pool.submit(self.warm)

    async def inspect(self, path: Path) -> dict[str, Any]:
        async with self._turns:
            return await self._inspect(path)

    async def _inspect(self, path: Path) -> dict[str, Any]:
        pool = self._executor()
        future = asyncio.get_running_loop().run_in_executor(
            pool, self.check, str(path), self.limits
        )
        try:
            status, first, second = await asyncio.wait_for(future, self.timeout_s)
        except TimeoutError:
            self._discard(pool)
            raise self.error(
                "body", f"validating the file took longer than {self.timeout_s:g} s"
            ) from None
        except BrokenProcessPool:
            self._discard(pool)
            log.warning("an upload validator died on an upload; replaced")
            raise self.error(
                "body", "the file could not be validated (its reader ran out of memory or crashed)"
            ) from None
        if status == "bug":
            log.error("the reader failed on an upload: %s", second)
            raise self.error("body", "the file could not be read (see the server log)")
        if status == "error":
            raise self.error(str(first), str(second))
        return dict(first)

    def close(self) -> None:
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
