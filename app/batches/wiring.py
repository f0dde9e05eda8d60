"""install(app, settings, service): everything batches add to the app, in one call.

create_app calls it once. It builds the database, hub, runner and BatchService, puts the
service on `app.state.batches`, adds the routes, and wraps the app's lifespan so batches
start after the store and workers (a resume needs both) and stop before them (items in
flight are abandoned cleanly, to resume on the next start).
"""

from __future__ import annotations

import sys
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from pydantic import ValidationError

from ..images.service import ImageService
from ..render_service import RenderService
from ..routes import batches as routes
from ..scenes.service import SceneService
from ..settings import ServiceSettings, setting_errors
from .db import BatchDB
from .hub import ProgressHub
from .runner import LocalRunner
from .service import BatchService
from .settings import BatchSettings

DB_NAME = "batches.sqlite3"


def install(
    app: FastAPI,
    settings: ServiceSettings,
    service: RenderService,
    scenes: SceneService | None = None,
    batch_settings: BatchSettings | None = None,
    images: ImageService | None = None,
) -> BatchService:
    batch_settings = batch_settings or _settings()
    db = BatchDB(settings.data_dir / DB_NAME)
    hub = ProgressHub()
    runner = LocalRunner(
        db,
        service,
        hub,
        settings.render_limits(),
        in_flight=batch_settings.in_flight(settings.workers),
        attempts=batch_settings.batch_item_attempts,
        retry_delay_s=batch_settings.batch_retry_delay_s,
        scenes=scenes.store if scenes is not None else None,
    )
    batches = BatchService(
        db,
        runner,
        hub,
        service,
        batch_settings,
        settings.render_limits(),
        max_item_output_bytes=settings.max_output_bytes,
        scenes=scenes,
        images=images,
    )
    app.state.batches = batches
    app.include_router(routes.router)
    _wrap_lifespan(app, batches.start, batches.stop)
    return batches


def _settings() -> BatchSettings:
    """BatchSettings from the environment; a bad value stops start-up naming the variable,
    as a bad ServiceSettings value does."""
    try:
        return BatchSettings()
    except ValidationError as exc:
        for line in setting_errors(exc):
            print(f"cubeprobe serve: invalid setting {line}", file=sys.stderr)
        raise SystemExit(2) from None


def _wrap_lifespan(
    app: FastAPI, start: Callable[[], Awaitable[None]], stop: Callable[[], Awaitable[None]]
) -> None:
    inner = app.router.lifespan_context

    @asynccontextmanager
    async def lifespan(app_: Any) -> AsyncIterator[Any]:
        async with inner(app_) as state:
            await start()
            try:
                yield state
            finally:
                await stop()

    app.router.lifespan_context = lifespan
