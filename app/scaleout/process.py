"""One `cubeprobe worker` pool process: its GL context, Redis clients and heartbeat.

Each pool process creates its GL context when it starts (worker_process_init), never in the
parent, which forks them, and keeps a heartbeat record in Redis for the replicas' /readyz
(health.py reads them). Its scene and image caches are sized by the same settings as the
local pool's.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .celery_app import HEARTBEAT_S, REGISTRY, REGISTRY_TTL_MS

if TYPE_CHECKING:
    from ..store.redis_tier import SharedTierWriter

log = logging.getLogger("cubeprobe.worker")


@dataclass
class WorkerConfig:
    shared_url: str
    shared_bytes: int
    input_ttl_s: float = 1800.0  # refreshed on each read of a staged scene or image
    scene_cache_bytes: int = 1024 << 20  # the renderer's LRU of imported scenes, per process
    image_cache_bytes: int = 1024 << 20  # the renderer's LRU of decoded images, per process


def preload_renderer() -> None:
    """Import the renderer in the main process, before Celery forks its pool: each pool
    process (a recycled one too) then starts with it, shared copy-on-write, instead of
    importing it again. No GL context here: each process creates its own."""
    import renderer.gltf.model  # noqa: F401
    import renderer.images  # noqa: F401
    import renderer.pipeline  # noqa: F401
    import renderer.render.gl_context  # noqa: F401
    import renderer.request  # noqa: F401

    from .. import respond  # noqa: F401


class ProcessState:
    """What one pool process holds: its GL renderer string, Redis clients, its counters."""

    def __init__(self, config: WorkerConfig) -> None:
        import redis

        from ..store.redis_tier import SharedTierWriter
        from .inputs import IMAGE, SCENE, RedisInputSource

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

    def forget(self) -> None:
        """Remove this process's heartbeat record (it is shutting down)."""
        self.redis.delete(f"{REGISTRY}{self.host}:{self.pid}")
