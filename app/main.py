"""create_app: wires settings, store, worker pool, metrics and routes into one FastAPI app.

Pipeline of a POST /cubemap, module by module:
  request_body (read within limit, validate) -> renderer.cache_key -> render_service
  (store lookup, single flight) -> workers (render faces + encode in a process) -> store
  -> respond. errors.py maps every failure to one problem+json answer.

Other code (the preview page, batch jobs) reaches the parts through `app.state.ctx`
(an AppContext): `ctx.service.get_or_render(req, priority=Priority.BATCH)`, and protects its
routes with `Depends(auth.require_key)`.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import metadata

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from starlette.types import ASGIApp

from renderer.images import ImageLimits

from .batches.wiring import install as install_batches
from .context import AppContext
from .http.access_log import AccessLog
from .http.auth import ApiKeys
from .http.errors import install_error_handlers
from .http.fast_reads import FastReads
from .http.request_body import BodyReader
from .http.security_headers import SecurityHeaders
from .images.inspect import image_inspector
from .images.service import ImageService
from .metrics import Metrics
from .openapi_spec import build_openapi
from .render_service import RenderService
from .routes import brdf_lut, cubemap, docs, health, images, metrics, preview, scenes
from .scenes.inspect import SceneInspector
from .scenes.service import SceneService
from .settings import ServiceSettings
from .store import ResultStore, build_store
from .store.content import ContentStore
from .workers import Executor, ProcessPool
from .workers.worker import WorkerOptions

DESCRIPTION = (
    "Renders seam-free cube-map probes (six faces of a 3D scene) with OpenGL in worker "
    "processes, and caches every result under a key derived from the request's meaning. "
    "Errors are RFC 9457 problem+json bodies."
)


# Processes that parse and validate big bodies (app/validation_pool.py); each holds one body.
VALIDATION_PROCESSES = 2


def _version() -> str:
    try:
        return metadata.version("cubeprobe")
    except metadata.PackageNotFoundError:
        return "0"


class CubeprobeAPI(FastAPI):
    def build_middleware_stack(self) -> ASGIApp:
        # Outside Starlette's ServerErrorMiddleware, so even a 500 gets logged and the
        # security headers; FastReads answers plain reads of in-memory results (see there).
        ctx: AppContext = self.state.ctx
        inner = FastReads(super().build_middleware_stack(), ctx)
        return AccessLog(SecurityHeaders(inner), ctx.metrics)


def create_app(
    settings: ServiceSettings | None = None,
    executor: Executor | None = None,
    store: ResultStore | None = None,
) -> FastAPI:
    """The service. `executor` and `store` replace the local defaults (a process pool, memory
    + disk tiers under data_dir) when given."""
    settings = settings or ServiceSettings()
    metrics_ = Metrics()
    scene_service = SceneService(
        ContentStore(settings.data_dir / "scenes", settings.scene_store_bytes),
        SceneInspector(
            settings.render_limits(),
            settings.scene_validate_processes,
            settings.scene_validate_timeout_s,
        ),
        settings.max_scene_bytes,
    )
    image_service = ImageService(
        ContentStore(settings.data_dir / "images", settings.image_store_bytes),
        image_inspector(
            ImageLimits(max_pixels=settings.max_image_pixels),
            settings.scene_validate_processes,
            settings.scene_validate_timeout_s,
        ),
        settings.max_image_bytes,
    )
    scale = None
    if settings.broker_url or settings.shared_cache_url:  # README "Scale-out"; else untouched
        from .scaleout.wiring import build_scaleout

        scale = build_scaleout(settings)
        store = store or scale.store
    if executor is None and settings.workers > 0:
        executor = ProcessPool(
            workers=settings.workers,
            queue_size=settings.queue_size,
            batch_queue_size=settings.batch_queue_size,
            deadline_s=settings.render_deadline_s,
            recycle_after=settings.recycle_after,
            retry_after_s=settings.retry_after_s,
            start_timeout_s=settings.worker_start_timeout_s,
            start_method=settings.worker_start_method,
            options=WorkerOptions(
                scene_source=scene_service.source(),
                scene_cache_bytes=settings.worker_scene_cache_bytes,
                image_source=image_service.source(),
                image_cache_bytes=settings.worker_image_cache_bytes,
            ),
            on_render=metrics_.observe_render,
        )
    if isinstance(executor, ProcessPool) and settings.scene_warmup:
        scene_service.on_upload = executor.warm_scene  # README "Workers": uploads warm them
    if scale is not None and settings.broker_url:
        from .scaleout.wiring import remote_executor, stage_uploads

        readers = {"scene": scene_service.store.read, "image": image_service.store.read}
        executor = remote_executor(settings, scale.tier, executor, metrics_, readers)
        stage_uploads(executor, scene_service, image_service)  # the remote scene warm-up
    assert executor is not None  # settings refuse workers=0 without a broker
    store = store or build_store(
        settings.data_dir, settings.memory_cache_bytes, settings.disk_cache_bytes
    )
    service = RenderService(executor, store, scale.replicas if scale is not None else None)
    reader = BodyReader(
        settings.max_body_bytes,
        settings.max_inflight_body_bytes,
        settings.body_timeout_s,
        processes=VALIDATION_PROCESSES,
    )
    metrics_.bind(service)
    metrics_.bind_scenes(scene_service.store)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        await store.open()
        await scene_service.open()
        await image_service.open()
        await executor.start()
        try:
            yield
        finally:
            reader.stop()
            await executor.stop()
            scene_service.close()
            image_service.close()

    app = CubeprobeAPI(
        title="cubeprobe",
        version=_version(),
        description=DESCRIPTION,
        lifespan=lifespan,
        docs_url=None,  # app/routes/docs.py serves Swagger UI without a CDN, under the CSP
        redoc_url=None,
        openapi_url="/openapi.json",
    )
    app.state.body_reader = reader
    app.state.ctx = AppContext(
        settings=settings,
        limits=settings.render_limits(),
        service=service,
        metrics=metrics_,
        api_keys=ApiKeys(settings.api_keys, settings.protect_reads),
        scenes=scene_service,
        images=image_service,
    )
    app.state.scenes = scene_service
    install_error_handlers(app)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "HEAD", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "If-None-Match", "Range", "Accept"],
            expose_headers=["ETag", "X-Cache", "Location", "Content-Disposition", "Retry-After"],
            max_age=600,
        )
    for module in (cubemap, brdf_lut, scenes, images, health, metrics, preview, docs):
        app.include_router(module.router)
    # routes, runner, lifespan: app/batches/
    install_batches(app, settings, service, scene_service, images=image_service)
    app.openapi = lambda: build_openapi(app)  # type: ignore[method-assign]
    return app
