"""One worker slot: a worker process (one GL context) and the thread that drives it.

The slot thread sends its worker a job, waits on the pipe with the deadline, and replaces the
process when it dies, overruns, fails too often or has done `recycle_after` renders.
"""

from __future__ import annotations

import logging
import threading
import time
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import TYPE_CHECKING, Protocol

from . import health, warmup
from .base import (
    ExecutorError,
    RendererUnavailable,
    RenderFailed,
    RenderOutput,
    RenderTimeout,
    SceneRefused,
    WorkerCrashed,
    WorkerInfo,
)
from .job_queue import Job
from .worker import worker_main

if TYPE_CHECKING:
    from multiprocessing.context import ForkServerContext, SpawnContext

    from renderer.request import RenderRequest

    from .job_queue import JobQueue
    from .warmup import Warmups
    from .worker import WorkerOptions

log = logging.getLogger("cubeprobe.workers")

_IDLE_POLL_S = 0.5  # how often an idle slot checks that its worker is still alive
# Renders that fail in a row before the worker is checked with a trivial probe render and,
# if that fails too, replaced: a process whose every render fails (a broken GL context) must
# not answer 500 forever, but bad requests alone must not churn healthy workers.
FAILURES_BEFORE_REPLACING = 3
_MAX_BACKOFF_S = 30.0
RECENT_SCENES = 16  # scene ids remembered per worker for affinity


class SlotHost(Protocol):
    """What a slot needs of its pool (pool.ProcessPool, which imports this module)."""

    ctx: SpawnContext | ForkServerContext
    deadline_s: float
    recycle_after: int
    start_timeout_s: float
    options: WorkerOptions
    queue: JobQueue
    stopping: bool
    warmups: Warmups

    def any_ready(self) -> bool: ...

    def count(self, name: str) -> None: ...

    def observe(self, req: RenderRequest, seconds: float, outcome: str) -> None: ...


class _WorkerStartError(Exception):
    pass


class Slot:
    """One worker process and the thread that drives it."""

    def __init__(self, pool: SlotHost, index: int) -> None:
        self.pool = pool
        self.index = index
        self.proc: BaseProcess | None = None
        self.conn: Connection | None = None
        self.state = "starting"
        self.pid: int | None = None
        self.renderer: str | None = None
        self.renders = 0
        self.failures_in_row = 0
        self.error: str | None = None
        # Scene ids this worker rendered lately, newest last: its renderer's LRU likely
        # still holds them. A tuple, replaced whole, so other slots read it without a lock.
        self.recent_scenes: tuple[str, ...] = ()
        self.warming: str | None = None  # the scene being imported by a warm-up now
        self.thread = threading.Thread(target=self._run, name=f"cubeprobe-slot-{index}")
        self.thread.daemon = True

    def info(self) -> WorkerInfo:
        return WorkerInfo(self.index, self.state, self.pid, self.renderer, self.renders, self.error)

    def holds(self, scene_id: str) -> bool:
        return scene_id in self.recent_scenes or scene_id == self.warming

    def _rendered_scene(self, scene_id: str) -> None:
        kept = [s for s in self.recent_scenes if s != scene_id][-(RECENT_SCENES - 1) :]
        self.recent_scenes = (*kept, scene_id)

    # -- the slot thread -------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._loop()
        except BaseException:
            # A dead slot thread would leave its jobs waiting forever: say so loudly.
            log.exception("worker slot %d stopped on an unexpected error", self.index)
            self.state, self.error = "failed", "slot thread stopped"
            raise

    def _loop(self) -> None:
        backoff = 0.5
        pool = self.pool
        while not pool.stopping:
            if self.proc is None:
                try:
                    self._start_worker()
                    backoff = 0.5
                except _WorkerStartError as exc:
                    self.state, self.error = "failed", str(exc)
                    pool.count("start_failed")
                    log.error("worker %d could not start: %s", self.index, exc)
                    # Fail work rather than let it wait for a GL context that may never
                    # come, but only while no other worker can take it.
                    job = None if pool.any_ready() else pool.queue.take(timeout=backoff)
                    if job is not None and pool.any_ready() and pool.queue.requeue(job):
                        job = None  # a healthy worker came up meanwhile: it is theirs
                    if job is None:
                        time.sleep(backoff if pool.any_ready() else 0)
                    elif job.future.set_running_or_notify_cancel():
                        job.future.set_exception(RendererUnavailable(str(exc)))
                    backoff = min(backoff * 2, _MAX_BACKOFF_S)
                    continue
            # Pending warm-ups: take a job if one waits, else warm at once (idle-only).
            job = pool.queue.take(timeout=0 if pool.warmups else _IDLE_POLL_S, holder=self)
            if job is None:
                if self.proc is not None and self._worker_gone():
                    self._discard_worker(None if pool.stopping else "crashed")
                elif self.proc is not None and not pool.stopping:
                    self._warm_next()
                continue
            if not job.future.set_running_or_notify_cancel():
                continue  # nobody waits for it any more
            if self.proc is None or self._worker_gone():
                # Died while idle: this job is not its fault, so give it a fresh worker.
                self._discard_worker("crashed")
                try:
                    self._start_worker()
                except _WorkerStartError as exc:
                    self.state, self.error = "failed", str(exc)
                    job.future.set_exception(RendererUnavailable(str(exc)))
                    continue
            try:
                self._run_job(job)
            except Exception as exc:  # a bug here must fail one job, not the slot
                log.exception("worker slot %d failed a job", self.index)
                self._discard_worker("crashed")
                if not job.future.done():
                    job.future.set_exception(RenderFailed(str(exc)))
            if self.proc is not None and self.renders >= pool.recycle_after:
                self._discard_worker("recycled", graceful=True)
            elif self.proc is not None and self.failures_in_row >= FAILURES_BEFORE_REPLACING:
                if health.renders_a_probe(self.conn, self.pool.deadline_s):
                    self.failures_in_row = 0  # the requests were bad, not the worker
                else:
                    self._discard_worker("failing")
            elif self.state == "busy":
                self.state = "ready"
        self._discard_worker(None, graceful=True)
        self.state = "stopped"

    def _warm_next(self) -> None:
        """Import the next pending scene into the worker's cache (see warmup.py)."""
        pool, conn = self.pool, self.conn
        if conn is None:
            return
        scene_id = pool.warmups.next()
        if scene_id is None:
            return
        self.state, self.warming = "busy", scene_id
        pool.queue.warming(self, True)
        outcome = "crashed"
        try:
            outcome = warmup.exchange(conn, scene_id, pool.deadline_s)
            if outcome in ("imported", "hit"):
                self._rendered_scene(scene_id)
        finally:
            self.warming = None
            pool.queue.warming(self, False)
            pool.count(f"warmup_{outcome}")
        if outcome in ("timeout", "crashed"):
            self._discard_worker("deadline" if outcome == "timeout" else "crashed")
        else:
            self.state = "ready"

    def _worker_gone(self) -> bool:
        # An idle worker never writes, so a readable pipe means EOF: it died. The pipe, not
        # Process.is_alive(), is the truth: with forkserver, is_alive() also turns False when
        # the fork server (not the worker) gets a signal.
        try:
            return self.conn is None or self.conn.poll(0)
        except OSError:
            return True

    def _start_worker(self) -> None:
        pool = self.pool
        self.state, self.error = "starting", None
        self.renderer, self.pid, self.renders = None, None, 0
        parent_conn, child_conn = pool.ctx.Pipe(duplex=True)
        proc = pool.ctx.Process(
            target=worker_main,
            args=(child_conn, pool.options),
            name=f"cubeprobe-worker-{self.index}",
            daemon=True,
        )
        try:
            proc.start()
        except Exception as exc:  # e.g. spawn refusing to run from an unguarded __main__
            parent_conn.close()
            raise _WorkerStartError(f"cannot start a worker process: {exc}") from exc
        finally:
            child_conn.close()  # else the parent keeps the pipe open and never sees a death
        self.proc, self.conn, self.pid = proc, parent_conn, proc.pid
        try:
            if not parent_conn.poll(pool.start_timeout_s):
                raise _WorkerStartError("timed out creating the GL context")
            msg = parent_conn.recv()
        except (EOFError, OSError) as exc:
            self._discard_worker(None)
            raise _WorkerStartError(f"worker exited during start-up ({exc!r})") from exc
        except _WorkerStartError:
            self._discard_worker(None)
            raise
        if msg[0] != "ready":
            self._discard_worker(None)
            raise _WorkerStartError(msg[1])
        _, self.renderer, self.pid = msg
        self.state = "ready"
        log.info("worker %d ready: pid %s, %s", self.index, self.pid, self.renderer)

    def _run_job(self, job: Job) -> None:
        pool, conn = self.pool, self.conn
        assert conn is not None
        self.state = "busy"
        started = time.monotonic()
        outcome = "ok"
        try:
            conn.send(job.req)
            if not conn.poll(pool.deadline_s):
                outcome = "timeout"
                self._discard_worker("deadline")
                raise RenderTimeout(f"no result within {pool.deadline_s:g} s")
            msg = conn.recv()
            if msg[0] == "refused":  # the request's scene, not the worker, is at fault
                outcome = "error"
                raise SceneRefused(msg[1], msg[2])
            if msg[0] == "error":
                outcome = "error"
                self.failures_in_row += 1
                raise RenderFailed(msg[1])
            data = conn.recv_bytes()
            if msg[3] == "miss":  # the render imported its scene: the first probe waited
                pool.count("scene_imports_render")
            self.renders += 1
            self.failures_in_row = 0
            if job.scene is not None:
                self._rendered_scene(job.scene)
            job.future.set_result(RenderOutput(data, msg[1], msg[2], self.pid or 0))
        except (EOFError, OSError) as exc:
            outcome = "crashed"
            proc = self.proc
            if proc is not None:
                proc.join(timeout=2)  # reap it: until then its exit code reads None
            how = health.describe_exit(proc.exitcode if proc is not None else None)
            self._discard_worker("crashed")
            log.error("worker %d died during a render (%s)", self.index, how)
            job.future.set_exception(WorkerCrashed(f"worker died ({exc!r})"))
        except ExecutorError as exc:
            job.future.set_exception(exc)
        finally:
            pool.observe(job.req, time.monotonic() - started, outcome)

    def _discard_worker(self, reason: str | None, graceful: bool = False) -> None:
        proc, conn = self.proc, self.conn
        self.proc = self.conn = None
        if proc is None:
            return
        if reason is not None:
            self.pool.count(f"restart_{reason}")
            log.warning("replacing worker %d (pid %s): %s", self.index, proc.pid, reason)
        if graceful and conn is not None and proc.is_alive():
            try:
                conn.send(None)
                proc.join(timeout=5)
            except OSError:
                pass
        if proc.is_alive():
            proc.kill()
        proc.join(timeout=5)
        if conn is not None:
            conn.close()
        self.state, self.renderer, self.failures_in_row = "starting", None, 0
        self.recent_scenes = ()  # a new process starts with an empty scene cache
