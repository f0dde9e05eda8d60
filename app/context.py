"""What route handlers need from the app, in one typed object on `app.state.ctx`."""

from __future__ import annotations

from dataclasses import dataclass

from starlette.requests import Request

from renderer.limits import RenderLimits

from .http.auth import ApiKeys
from .images.service import ImageService
from .metrics import Metrics
from .render_service import RenderService
from .scenes.service import SceneService
from .settings import ServiceSettings


@dataclass(frozen=True)
class AppContext:
    settings: ServiceSettings
    limits: RenderLimits
    service: RenderService
    metrics: Metrics
    api_keys: ApiKeys
    scenes: SceneService
    images: ImageService


def context(request: Request) -> AppContext:
    ctx: AppContext = request.app.state.ctx
    return ctx


def note(request: Request, **fields: object) -> None:
    """Add fields to this request's access-log line (key, cache, render_ms)."""
    fields_so_far = getattr(request.state, "log_fields", None)
    if fields_so_far is None:
        fields_so_far = request.state.log_fields = {}
    fields_so_far.update(fields)
