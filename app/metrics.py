"""Prometheus metrics, one registry per app instance (so tests and several apps never share
counters). Request and render-time series are pushed as they happen; executor and cache
counters are pulled from their `status()`/`stats()` at scrape time, so those parts need no
Prometheus dependency."""

from __future__ import annotations

from collections.abc import Iterator

from prometheus_client import CollectorRegistry, Counter, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, Metric
from prometheus_client.registry import Collector

from renderer.request import RenderRequest

from .render_service import RenderService
from .store.content import ContentStore
from .workers.warmup import OUTCOMES as WARMUP_OUTCOMES

CONTENT_TYPE = "text/plain; version=0.0.4; charset=utf-8"
_RENDER_BUCKETS = (0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120)


def size_label(size: int) -> str:
    """Face size rounded up to a power of two: a bounded label set however sizes vary."""
    return str(1 << max(0, size - 1).bit_length())


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "cubeprobe_http_requests",
            "HTTP requests by route template, method and status.",
            ["route", "method", "status"],
            registry=self.registry,
        )
        self.request_seconds = Histogram(
            "cubeprobe_http_request_duration_seconds",
            "Time from request start to the end of the response, by route template.",
            ["route"],
            registry=self.registry,
        )
        self.render_seconds = Histogram(
            "cubeprobe_render_duration_seconds",
            "Wall time of successful renders in a worker (queueing excluded), by face size "
            "rounded up to a power of two.",
            ["size"],
            buckets=_RENDER_BUCKETS,
            registry=self.registry,
        )
        self.fast_reads = Counter(
            "cubeprobe_fast_reads",
            "Plain GET/HEAD of an in-memory result, answered before routing (app/http/fast_reads).",
            registry=self.registry,
        )

        self.remote_seconds: Histogram | None = None  # with remote workers only

    def enable_remote(self) -> None:
        self.remote_seconds = Histogram(
            "cubeprobe_remote_render_duration_seconds",
            "Time from sending a render to a remote worker to having its result (queueing "
            "and the shared-tier read included).",
            buckets=(0.002, 0.005, *_RENDER_BUCKETS),
            registry=self.registry,
        )

    def observe_remote(self, seconds: float) -> None:
        if self.remote_seconds is not None:
            self.remote_seconds.observe(seconds)

    def observe_render(self, req: RenderRequest, seconds: float, outcome: str) -> None:
        if outcome == "ok":
            self.render_seconds.labels(size_label(req.size)).observe(seconds)

    def bind(self, service: RenderService) -> None:
        self.registry.register(_StateCollector(service))

    def bind_scenes(self, store: ContentStore) -> None:
        self.registry.register(_SceneCollector(store))

    def exposition(self) -> bytes:
        return generate_latest(self.registry)


class _SceneCollector(Collector):
    """The uploaded-scene store (app/store/content.py)."""

    def __init__(self, store: ContentStore) -> None:
        self.store = store

    def collect(self) -> Iterator[Metric]:
        yield GaugeMetricFamily(
            "cubeprobe_scenes_bytes", "Bytes of uploaded scenes stored.", value=self.store.bytes
        )
        yield GaugeMetricFamily(
            "cubeprobe_scenes_stored", "Uploaded scenes stored.", value=len(self.store)
        )
        yield CounterMetricFamily(
            "cubeprobe_scenes_evictions",
            "Scenes evicted to stay within CUBEPROBE_SCENE_STORE_BYTES.",
            value=self.store.evictions,
        )


class _StateCollector(Collector):
    def __init__(self, service: RenderService) -> None:
        self.service = service

    def collect(self) -> Iterator[Metric]:
        status = self.service.executor.status()
        counts = status.counters

        renders = CounterMetricFamily(
            "cubeprobe_renders", "Render attempts by outcome.", labels=["outcome"]
        )
        for outcome in ("ok", "error", "timeout", "crashed"):
            renders.add_metric([outcome], counts.get(f"render_{outcome}", 0))
        yield renders

        restarts = CounterMetricFamily(
            "cubeprobe_worker_restarts",
            "Worker processes replaced, by reason.",
            labels=["reason"],
        )
        for reason in ("crashed", "deadline", "recycled", "failing"):
            restarts.add_metric([reason], counts.get(f"restart_{reason}", 0))
        yield restarts
        yield CounterMetricFamily(
            "cubeprobe_worker_start_failures",
            "Worker processes that could not create a GL context.",
            value=counts.get("start_failed", 0),
        )

        workers = GaugeMetricFamily(
            "cubeprobe_workers", "Worker processes by state.", labels=["state"]
        )
        for state in ("starting", "ready", "busy", "failed"):
            workers.add_metric([state], sum(w.state == state for w in status.workers))
        yield workers

        depth = GaugeMetricFamily(
            "cubeprobe_queue_depth", "Renders waiting for a worker.", labels=["priority"]
        )
        capacity = GaugeMetricFamily(
            "cubeprobe_queue_capacity", "Most renders that may wait.", labels=["priority"]
        )
        for name, n in status.queued.items():
            depth.add_metric([name], n)
            capacity.add_metric([name], status.capacity[name])
        yield depth
        yield capacity
        yield CounterMetricFamily(
            "cubeprobe_queue_rejected",
            "Renders refused because their queue was full (503).",
            value=counts.get("rejected", 0),
        )
        yield CounterMetricFamily(
            "cubeprobe_scene_render_imports",
            "glTF renders that had to import and upload their scene (a cold worker).",
            value=counts.get("scene_imports_render", 0),
        )
        warmups = CounterMetricFamily(
            "cubeprobe_scene_warmups",
            "Scene warm-ups after POST /scenes, per worker, by outcome.",
            labels=["outcome"],
        )
        for outcome in WARMUP_OUTCOMES:
            warmups.add_metric([outcome], counts.get(f"warmup_{outcome}", 0))
        yield warmups
        if any(name.startswith("input_") for name in counts):  # a remote executor's
            inputs = CounterMetricFamily(
                "cubeprobe_remote_inputs",
                "Uploaded scenes and images a remote render named, by what staging them in "
                "Redis took: hit (there already), staged (read from the store and SET), "
                "restaged (a worker did not find one; sent again), missing (such tasks).",
                labels=["outcome"],
            )
            for outcome in ("hit", "staged", "restaged", "missing"):
                inputs.add_metric([outcome], counts.get(f"input_{outcome}", 0))
            yield inputs
        if "requeued_lost" in counts:  # a remote executor's reaper (app/scaleout/reaper.py)
            yield CounterMetricFamily(
                "cubeprobe_remote_tasks_requeued",
                "Tasks this replica put back on their queue because the worker holding them "
                "stopped renewing its task lease (its machine died or stopped).",
                value=counts["requeued_lost"],
            )
        yield CounterMetricFamily(
            "cubeprobe_scene_affinity",
            "glTF renders taken by a worker that had rendered their scene recently.",
            value=counts.get("scene_affinity_hits", 0),
        )

        lookups = CounterMetricFamily(
            "cubeprobe_cache_requests",
            "Requests answered from the cache (hit, single-flight waiters included) or "
            "by rendering (miss).",
            labels=["result"],
        )
        lookups.add_metric(["hit"], self.service.hits)
        lookups.add_metric(["miss"], self.service.misses)
        yield lookups
        yield CounterMetricFamily(
            "cubeprobe_singleflight_shared",
            "Requests that waited for a render already in progress for the same key.",
            value=self.service.flights.shared,
        )

        tiers = self.service.store.stats()
        families: dict[str, CounterMetricFamily | GaugeMetricFamily] = {
            "hits": CounterMetricFamily(
                "cubeprobe_cache_hits", "Cache tier hits.", labels=["tier"]
            ),
            "misses": CounterMetricFamily(
                "cubeprobe_cache_misses", "Cache tier misses.", labels=["tier"]
            ),
            "evictions": CounterMetricFamily(
                "cubeprobe_cache_evictions", "Entries evicted to stay in bounds.", labels=["tier"]
            ),
            "errors": CounterMetricFamily(
                "cubeprobe_cache_errors", "Cache I/O failures (served as misses).", labels=["tier"]
            ),
            "corrupt": CounterMetricFamily(
                "cubeprobe_cache_corrupt",
                "Entries that failed their checksum or length check and were deleted.",
                labels=["tier"],
            ),
            "bytes": GaugeMetricFamily("cubeprobe_cache_bytes", "Bytes held.", labels=["tier"]),
            "entries": GaugeMetricFamily(
                "cubeprobe_cache_entries", "Entries held.", labels=["tier"]
            ),
        }
        for tier, stats in tiers.items():
            for field, family in families.items():
                family.add_metric([tier], getattr(stats, field))
        yield from families.values()
