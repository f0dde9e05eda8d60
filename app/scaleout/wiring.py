"""Builds the scale-out parts from settings (only called when one of them is set)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ..images.service import ImageService
from ..scenes.service import SceneService
from ..settings import ServiceSettings
from ..store import DiskStore, MemoryStore, TieredStore
from ..store.redis_tier import RedisTier
from ..workers import Executor
from .lease import ReplicaFlights


@dataclass
class ScaleOut:
    store: TieredStore
    replicas: ReplicaFlights
    tier: RedisTier


def shared_url(settings: ServiceSettings) -> str | None:
    """The shared tier lives on the broker's Redis unless given its own."""
    return settings.shared_cache_url or settings.broker_url


def build_scaleout(settings: ServiceSettings) -> ScaleOut:
    import redis.asyncio

    url = shared_url(settings)
    assert url is not None
    client = redis.asyncio.Redis.from_url(url, socket_connect_timeout=1, socket_timeout=10)
    tier = RedisTier(client, settings.shared_cache_bytes)
    store = TieredStore(
        MemoryStore(settings.memory_cache_bytes),
        DiskStore(settings.data_dir / "cache", settings.disk_cache_bytes),
        shared=tier,
    )
    replicas = ReplicaFlights(client, settings.lease_s, settings.retry_after_s)
    return ScaleOut(store, replicas, tier)


def remote_executor(
    settings: ServiceSettings,
    tier: RedisTier,
    local: Executor | None,
    metrics: object,
    readers: Mapping[str, Callable[[str], bytes]] | None = None,
) -> Executor:
    """The CeleryExecutor; `readers` (kind -> the store's read) stage uploaded inputs."""
    from ..metrics import Metrics
    from .executor import CeleryExecutor

    assert settings.broker_url is not None and isinstance(metrics, Metrics)
    metrics.enable_remote()
    return CeleryExecutor(
        settings.broker_url,
        tier,
        queue_size=settings.queue_size,
        batch_queue_size=settings.batch_queue_size,
        deadline_s=settings.render_deadline_s,
        retry_after_s=settings.retry_after_s,
        fallback=local,
        on_render=metrics.observe_render,
        on_remote=metrics.observe_remote,
        readers=readers,
        input_ttl_s=settings.input_ttl_s,
        task_lease_s=settings.task_lease_s,
    )


def stage_uploads(executor: Executor, scenes: SceneService, images: ImageService) -> None:
    """After each upload, the replica puts the file into Redis for the remote workers (the
    remote form of the local pool's scene warm-up, which still runs for a local fallback)."""
    from .executor import CeleryExecutor

    assert isinstance(executor, CeleryExecutor)
    local = scenes.on_upload

    def scene_uploaded(scene_id: str) -> None:
        executor.stage_upload("scene", scene_id)
        if local is not None:
            local(scene_id)

    scenes.on_upload = scene_uploaded
    images.on_upload = lambda image_id: executor.stage_upload("image", image_id)
