"""The worker's side of the Celery app (celery_app.py): each pool process's state and the
render task that `cubeprobe worker` runs.

Each pool process creates its GL context when it starts (worker_process_init), never in the
parent, which forks them, and keeps a heartbeat record in Redis for the replicas' /readyz.

The task never returns result bytes: it writes the entry into the shared Redis tier under
the cache key and returns metadata, which it also publishes on the sending replica's channel
(`reply`). It counts its deliveries in Redis, so a request that killed the process on both
of its deliveries is refused on the third instead of being retried forever. A task whose
result is in the shared tier already (the other copy of a promoted batch job) returns at once.

Inputs that are not in the task (app/scaleout/inputs.py): a request over INLINE_BYTES comes
as its summary and `staged_body`, its body read from Redis in the task's first pipeline and
expanded here with `full()`, as the local pool's worker does; uploaded scenes and images are
read from Redis through RedisInputSource into the process's scene and image caches (sized
by the same settings as the local pool's). An input not found there is answered `missing`
(the replica stages it again and resends); a file the importer refuses, `refused` with the
request field (422, as from the local pool).
"""

from __future__ import annotations

import json
import logging
import os
import signal
import socket
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .celery_app import (
    DELIVERIES,
    DONE,
    HEARTBEAT_S,
    MAX_DELIVERIES,
    QUEUES,
    REGISTRY,
    REGISTRY_TTL_MS,
    TASK,
)

if TYPE_CHECKING:
    from celery import Celery

    from ..store.redis_tier import SharedTierWriter

log = logging.getLogger("cubeprobe.worker")


@dataclass
class WorkerConfig:
    shared_url: str
    shared_bytes: int
    input_ttl_s: float = 1800.0  # refreshed on each read of a staged scene or image
    scene_cache_bytes: int = 1024 << 20  # the renderer's LRU of imported scenes, per process
    image_cache_bytes: int = 1024 << 20  # the renderer's LRU of decoded images, per process


class _ProcessState:
    """What one pool process holds: its GL renderer string, Redis clients, its counters."""

    def __init__(self, config: WorkerConfig) -> None:
        import redis

        from ..scaleout.inputs import IMAGE, SCENE, RedisInputSource
        from ..store.redis_tier import SharedTierWriter

        self.config = config
        self.redis = redis.Redis.from_url(config.shared_url, socket_connect_timeout=2)
        self.tier: SharedTierWriter = SharedTierWriter(self.redis, config.shared_bytes)
        ttl_ms = max(1, int(config.input_ttl_s * 1000))
        self.scenes = RedisInputSource(self.redis, SCENE, ttl_ms)
        self.images = RedisInputSource(self.redis, IMAGE, ttl_ms)
        self.host = socket.gethostname()
        self.pid = os.getpid()
        self.renders = 0
        self.state = "starting"
        self.renderer: str | None = None
        self.error: str | None = None
        try:
            from renderer.gltf.model import GltfError  # noqa: F401 - imported now
            from renderer.images import ImageError  # noqa: F401
            from renderer.pipeline import (
                render_request,
                set_image_cache_bytes,
                set_scene_cache_bytes,
            )
            from renderer.render.gl_context import renderer_string
            from renderer.request import RenderRequest

            from ..respond import rendered_result  # noqa: F401 - imported now, not on a task

            self.renderer = renderer_string()
            set_scene_cache_bytes(config.scene_cache_bytes)  # as app/workers/worker.py
            set_image_cache_bytes(config.image_cache_bytes)
            render_request(RenderRequest(size=2))  # compile shaders now, not on a request
            self.state = "ready"
        except Exception as exc:  # GLUnavailable, a missing driver
            self.state, self.error = "failed", f"{type(exc).__name__}: {exc}"
            log.error("worker process %d has no GL context: %s", self.pid, self.error)
        self._wake = threading.Event()
        threading.Thread(target=self._beat, name="cubeprobe-heartbeat", daemon=True).start()

    def _beat(self) -> None:
        from redis.exceptions import RedisError

        while True:
            try:
                self.publish()
            except RedisError:
                pass  # Redis is down: the key expires, the replicas see no worker
            self._wake.wait(HEARTBEAT_S)
            self._wake.clear()

    def beat_now(self) -> None:
        """Publish the heartbeat record now, from the heartbeat's thread (a state change
        shows at once, without a round trip on the render's path)."""
        self._wake.set()

    def publish(self, pipe: Any = None) -> None:
        """Write this process's heartbeat record (into `pipe` when given)."""
        info = {
            "host": self.host,
            "pid": self.pid,
            "state": self.state,
            "renderer": self.renderer,
            "renders": self.renders,
            "error": self.error,
        }
        target = self.redis if pipe is None else pipe
        target.set(f"{REGISTRY}{self.host}:{self.pid}", json.dumps(info), px=REGISTRY_TTL_MS)


_config: WorkerConfig | None = None
_state: _ProcessState | None = None


def install_worker(app: Celery, config: WorkerConfig) -> None:
    """Register the render task and the per-process start-up on `app` (worker side)."""
    from celery.signals import worker_process_init, worker_process_shutdown

    global _config
    _config = config

    @worker_process_init.connect(weak=False)
    def _init(**_: Any) -> None:
        global _state
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process decides when to stop
        assert _config is not None
        _state = _ProcessState(_config)

    @worker_process_shutdown.connect(weak=False)
    def _shutdown(**_: Any) -> None:
        if _state is not None:
            try:
                _state.redis.delete(f"{REGISTRY}{_state.host}:{_state.pid}")
            except Exception:
                pass

    app.task(name=TASK, bind=True)(render_task)


def render_task(
    self: Any,
    request_json: str,
    key: str,
    reply: str | None = None,
    staged_body: bool = False,
    promoted: bool = False,
) -> dict[str, Any]:
    """Render one request and store it in the shared tier; returns metadata only.
    `staged_body`: `request_json` is a summary, its body is in Redis (app/scaleout/inputs.py).
    `promoted`: the interactive copy of a batch task (celery_promotion.py).

    A pipeline before the render counts the delivery and sees whether the result is stored
    already; a plain interactive task skips it on its first delivery, where neither can be
    so (only a promoted job has two copies, and kombu marks a message it puts back after a
    death `redelivered`); on a redelivery the pipeline counts that first delivery too. A
    pipeline after it stores the result, marks the process ready and announces the metadata
    on `reply` (the replica's channel; without one, on the task's own `cubeprobe:done:<id>`).
    """
    state = _state
    if state is None:  # worker_process_init did not run (a solo pool)
        return {"status": "unavailable", "message": "this worker process has no GL context"}
    if state.state == "failed":
        return {"status": "unavailable", "message": state.error}
    from renderer.gltf.model import GltfError
    from renderer.images import ImageError
    from renderer.pipeline import ImageNotFound, SceneNotFound, render_request
    from renderer.request import RenderRequest

    from ..respond import rendered_result
    from ..scaleout.inputs import BODY, FIELDS, IMAGE, SCENE, input_key
    from ..store.base import StoredResult
    from ..store.redis_tier import PREFIX

    state.state = "busy"
    state.beat_now()
    info = self.request.delivery_info or {}
    counted = staged_body or promoted or info.get("routing_key") == QUEUES[1]
    delivery, stored = 1, False
    body: bytes | None = None
    if counted or info.get("redelivered"):
        with state.redis.pipeline(transaction=False) as pipe:
            if not counted:  # its first delivery went uncounted: count it now
                pipe.set(DELIVERIES + self.request.id, 1, nx=True, ex=3600)
            pipe.incr(DELIVERIES + self.request.id)
            pipe.expire(DELIVERIES + self.request.id, 3600)
            pipe.exists(PREFIX + key)
            if staged_body:
                pipe.get(input_key(BODY, key))
            replies = pipe.execute()[0 if counted else 1 :]
        delivery, stored = int(replies[0]), bool(replies[2])
        body = replies[3] if staged_body else None
    done: dict[str, Any] | None = None  # what the task returns; None while it raises
    result: StoredResult | None = None
    try:
        if stored:  # the other copy of a promoted job rendered it: nothing to do
            done = {"status": "ok", "key": key, "render_ms": 0.0, "encode_ms": 0.0,
                    "pid": state.pid, "delivery": delivery, "stored": True}  # fmt: skip
            return done
        if delivery > MAX_DELIVERIES:
            log.error("task %s killed its worker on every delivery; refused", self.request.id)
            done = {"status": "poison", "deliveries": delivery - 1}
            return done
        req = RenderRequest.model_validate_json(request_json)
        if staged_body:
            if body is None:  # gone from Redis since the replica put it there
                done = {"status": "missing", "kind": BODY, "id": key}
                return done
            req = req.summary(body).full()  # the big body is parsed here, not on the replica
        state.scenes.missing = state.images.missing = None
        try:
            out = render_request(req, state.scenes, state.images, key=key)
        except (SceneNotFound, ImageNotFound) as exc:
            kind = SCENE if isinstance(exc, SceneNotFound) else IMAGE
            source = state.scenes if kind == SCENE else state.images
            if source.missing is not None:  # staged, then gone: the replica stages it again
                done = {"status": "missing", "kind": kind, "id": source.missing}
            else:
                done = {"status": "refused", "field": FIELDS[kind], "message": exc.message}
            return done
        except ImageError as exc:
            done = {"status": "refused", "field": FIELDS[IMAGE], "message": exc.message}
            return done
        except GltfError as exc:
            done = {"status": "refused", "field": f"{FIELDS[SCENE]}: {exc.path}",
                    "message": exc.message}  # fmt: skip
            return done
        except Exception as exc:
            done = {"status": "error", "message": f"{type(exc).__name__}: {exc}"}
            return done
        result = rendered_result(req, key, out.data, out.render_ms, out.encode_ms)
        state.renders += 1
        done = {"status": "ok", "key": key, "render_ms": out.render_ms,
                "encode_ms": out.encode_ms, "pid": state.pid, "delivery": delivery}  # fmt: skip
        return done
    finally:
        state.state = "ready"
        with state.redis.pipeline(transaction=False) as pipe:
            if result is not None:
                state.tier.put(key, result, pipe)
            state.publish(pipe)
            if done is not None:  # interrupted (time limit, shutdown): Celery's record says
                # the waiting replica hears of it now, before Celery stores the same metadata
                if reply is not None:
                    pipe.publish(reply, json.dumps({"id": self.request.id, "result": done}))
                else:
                    pipe.publish(DONE + self.request.id, json.dumps(done))
            pipe.execute()
