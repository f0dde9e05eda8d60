"""The one table from exceptions to HTTP status and public message, and the handlers that
turn them into RFC 9457 `application/problem+json` bodies.

A rule's `public` text, when set, replaces the exception's own message: internal details
(worker messages, paths, tracebacks) stay in the log. Rules are matched on the exception's
class hierarchy, most specific first.
"""

from __future__ import annotations

import json
import logging
import re
import time
from dataclasses import dataclass
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.requests import ClientDisconnect
from starlette.routing import Match

from renderer.gltf.model import GltfError
from renderer.images import ImageError
from renderer.validate import field_path

from ..batches.errors import BatchesUnavailable, BatchNotFound
from ..images.service import ImageNotFound, ImagesUnavailable
from ..images.upload import ImageTooLarge, UnsupportedImageType
from ..scenes.service import SceneInUse, SceneNotFound, ScenesUnavailable
from ..scenes.upload import SceneTooLarge, UnsupportedSceneType
from ..workers import (
    BrokerUnavailable,
    QueueFull,
    RendererUnavailable,
    RenderFailed,
    RenderTimeout,
    SceneRefused,
    WorkerCrashed,
)
from .auth import Unauthorized
from .negotiation import RangeNotSatisfiable
from .output_guard import OutputTooLarge
from .request_body import (
    BodyTimeout,
    BodyTooLarge,
    MalformedJSON,
    ServerBusy,
    UnsupportedMediaType,
)
from .server_protocol import HeadersTooLarge, MalformedRequest

log = logging.getLogger("cubeprobe.errors")

PROBLEM_TYPE = "application/problem+json"
# A Python object's default repr (`<_io.BytesIO object at 0x7f...>`) inside a library's message.
_ADDRESS = re.compile(r"<([^<>]*?) at 0x[0-9a-fA-F]+>")
MAX_FIELD_ERRORS = 50


class NotFound(Exception):
    """No stored result under that key (never rendered, or evicted)."""


@dataclass(frozen=True)
class ErrorRule:
    exc: type[BaseException]
    status: int
    slug: str
    title: str
    public: str | None = None  # None: the exception's own (safe) message is the detail
    retry_after: bool = False


# fmt: off
ERROR_TABLE: tuple[ErrorRule, ...] = (
    ErrorRule(MalformedJSON, 400, "malformed-json", "Malformed JSON"),
    # Framing llhttp refuses (server_protocol.py answers it before any route is reached).
    ErrorRule(MalformedRequest, 400, "malformed-request", "Malformed HTTP request"),
    # The client left mid-upload; nobody reads this answer, but it is not a server error.
    ErrorRule(ClientDisconnect, 400, "incomplete-body", "Incomplete request body",
              "the client disconnected before the body was complete"),
    ErrorRule(Unauthorized, 401, "unauthorized", "Missing or wrong API key"),
    ErrorRule(NotFound, 404, "not-found", "No stored result for this key",
              "no stored result for this key: it was never rendered or has been evicted; "
              "POST the request again"),
    ErrorRule(BatchNotFound, 404, "batch-not-found", "No such batch",
              "no batch with this id on this server"),
    ErrorRule(BodyTimeout, 408, "body-timeout", "Request body too slow"),
    ErrorRule(SceneNotFound, 404, "scene-not-found", "No such scene",
              "no scene with this id: upload it with POST /scenes"),
    ErrorRule(ImageNotFound, 404, "image-not-found", "No such image",
              "no image with this id: upload it with POST /images"),
    ErrorRule(SceneInUse, 409, "scene-in-use", "Scene in use"),
    ErrorRule(BodyTooLarge, 413, "body-too-large", "Request body too large"),
    ErrorRule(SceneTooLarge, 413, "scene-too-large", "Scene file too large"),
    ErrorRule(ImageTooLarge, 413, "image-too-large", "Image file too large"),
    ErrorRule(UnsupportedMediaType, 415, "unsupported-media-type", "Unsupported media type"),
    ErrorRule(UnsupportedSceneType, 415, "unsupported-media-type", "Unsupported media type"),
    ErrorRule(UnsupportedImageType, 415, "unsupported-media-type", "Unsupported media type"),
    ErrorRule(RangeNotSatisfiable, 416, "range-not-satisfiable", "Range not satisfiable"),
    ErrorRule(HeadersTooLarge, 431, "headers-too-large", "Request header fields too large"),
    ErrorRule(ValidationError, 422, "invalid-request", "Invalid request"),
    ErrorRule(RequestValidationError, 422, "invalid-parameter", "Invalid parameter"),
    ErrorRule(OutputTooLarge, 422, "output-too-large", "Output too large"),
    # A glTF file the importer refuses: `errors` names its JSON path (accessors[4]).
    ErrorRule(GltfError, 422, "invalid-scene", "Invalid glTF scene"),
    # An image upload that is not a readable HDR image: `errors` names `body`.
    ErrorRule(ImageError, 422, "invalid-image", "Invalid image"),
    # Found by the worker: the scene was deleted or evicted after the request was checked.
    ErrorRule(SceneRefused, 422, "invalid-request", "Invalid request"),
    ErrorRule(RenderFailed, 500, "render-failed", "Render failed",
              "the renderer failed on this request"),
    ErrorRule(QueueFull, 503, "queue-full", "Render queue full",
              "all workers are busy and the queue is full; retry after Retry-After seconds",
              retry_after=True),
    ErrorRule(ServerBusy, 503, "server-busy", "Too many request bodies at once",
              retry_after=True),
    ErrorRule(WorkerCrashed, 503, "worker-crashed", "Render worker died",
              "the worker rendering this request died; a replacement is starting, retry",
              retry_after=True),
    ErrorRule(BrokerUnavailable, 503, "broker-unavailable", "Render broker unavailable",
              "the queue of the render workers (Redis) cannot be reached; retry after "
              "Retry-After seconds", retry_after=True),
    ErrorRule(RendererUnavailable, 503, "renderer-unavailable", "Renderer unavailable",
              "no render worker is available (GL context failed, or the service is stopping)",
              retry_after=True),
    ErrorRule(BatchesUnavailable, 503, "batches-unavailable", "Batches unavailable",
              "batch storage could not be opened; see the server log"),
    ErrorRule(ImagesUnavailable, 503, "images-unavailable", "Image uploads unavailable",
              "image storage could not be opened; see the server log"),
    ErrorRule(ScenesUnavailable, 503, "scenes-unavailable", "Scene uploads unavailable",
              "scene storage could not be opened; see the server log"),
    ErrorRule(RenderTimeout, 504, "render-timeout", "Render deadline passed",
              "the render passed its deadline; its worker was replaced"),
    # Starlette's own 404 (no route) and 405: status and title come from the exception.
    ErrorRule(StarletteHTTPException, 0, "http-<status>", ""),
    ErrorRule(Exception, 500, "internal-error", "Internal error", "internal error"),
)
# fmt: on


SHEDDING: tuple[type[BaseException], ...] = (QueueFull, ServerBusy)
SHED_LOG_INTERVAL_S = 10.0


class RateLimitedLog:
    """One warning per key per interval; the next one says how many were left out."""

    def __init__(self, interval_s: float) -> None:
        self.interval_s = interval_s
        self._last: dict[str, float] = {}
        self._skipped: dict[str, int] = {}

    def warn(self, key: str, path: str) -> None:
        now = time.monotonic()
        if now - self._last.get(key, -self.interval_s) < self.interval_s:
            self._skipped[key] = self._skipped.get(key, 0) + 1
            return
        skipped = self._skipped.pop(key, 0)
        self._last[key] = now
        log.warning(
            "503 %s on %s (%d more in the last %g s not logged)",
            key,
            path,
            skipped,
            self.interval_s,
        )


_shed_log = RateLimitedLog(SHED_LOG_INTERVAL_S)


def rule_for(exc: BaseException) -> ErrorRule:
    for cls in type(exc).__mro__:
        for rule in ERROR_TABLE:
            if rule.exc is cls:
                return rule
    return ERROR_TABLE[-1]


def _allowed_methods(request: Request) -> str:
    """Every method of every route on this path: Starlette's 405 names only the first
    route's (GET /batches/{id} and DELETE /batches/{id} are two routes)."""
    methods: set[str] = set()
    todo = list(request.app.routes)
    while todo:
        route = todo.pop()
        match, _ = route.matches(request.scope)
        if match is Match.NONE:
            continue
        inner = getattr(route, "original_router", None)  # an included router: its routes
        if inner is not None:
            todo += inner.routes
        methods |= set(getattr(route, "methods", None) or ())
    return ", ".join(sorted(methods))


def _field_errors(exc: BaseException) -> list[dict[str, str]]:
    if isinstance(exc, ValidationError):
        raw = exc.errors()
        locs = [tuple(e["loc"]) for e in raw]
    elif isinstance(exc, RequestValidationError):
        raw = list(exc.errors())
        locs = [tuple(e["loc"])[1:] or tuple(e["loc"]) for e in raw]  # drop 'path'/'query'
    elif isinstance(exc, GltfError):
        return [{"field": exc.path, "message": exc.message}]
    elif isinstance(exc, ImageError):
        return [{"field": exc.field, "message": exc.message}]
    elif isinstance(exc, SceneRefused):
        return [{"field": exc.field, "message": exc.message}]
    else:
        return []
    return [
        {"field": field_path(loc), "message": str(e["msg"])}
        for loc, e in zip(locs, raw, strict=True)
    ][:MAX_FIELD_ERRORS]


def public_text(text: str) -> str:
    """`text` without Python object addresses: they say nothing to a client and tell an
    attacker about the server's memory layout."""
    return _ADDRESS.sub(r"<\1>", text)


def problem(
    request: Request,
    status: int,
    slug: str,
    title: str,
    detail: str,
    headers: dict[str, str] | None = None,
    errors: list[dict[str, str]] | None = None,
) -> Response:
    body: dict[str, Any] = {
        "type": f"urn:cubeprobe:problem:{slug}",
        "title": title,
        "status": status,
        "detail": public_text(detail),
        "instance": request.url.path,
    }
    if errors:
        body["errors"] = [{**e, "message": public_text(e["message"])} for e in errors]
    return JSONResponse(
        body,
        status_code=status,
        media_type=PROBLEM_TYPE,
        headers={"Cache-Control": "no-store", **(headers or {})},
    )


async def handle(request: Request, exc: Exception) -> Response:
    rule = rule_for(exc)
    headers: dict[str, str] = {}
    if isinstance(exc, StarletteHTTPException):
        status = exc.status_code
        title = HTTPStatus(status).phrase
        detail = exc.detail if isinstance(exc.detail, str) else title
        headers.update(exc.headers or {})
        if status == 405:
            headers["Allow"] = _allowed_methods(request) or headers.get("Allow", "")
        return problem(request, status, f"http-{status}", title, detail, headers)
    errors = _field_errors(exc)
    if errors:
        detail = "; ".join(f"{e['field']}: {e['message']}" for e in errors[:5])
        if len(errors) > 5:
            detail += f"; and {len(errors) - 5} more"
    else:
        detail = rule.public or str(exc) or rule.title
    if rule.retry_after:
        seconds = (
            getattr(exc, "retry_after_s", None) or request.app.state.ctx.settings.retry_after_s
        )
        headers["Retry-After"] = str(seconds)
    headers.update(getattr(exc, "headers", None) or {})  # e.g. WWW-Authenticate, Content-Range
    if rule.exc in SHEDDING:
        # Load shedding is the server working as designed under load: a warning, at most
        # one line per kind per SHED_LOG_INTERVAL_S, with the count of those not logged.
        _shed_log.warn(rule.slug, request.url.path)
    elif rule.status >= 500:
        # The real reason goes to the log only; the client gets rule.public.
        log.error(
            "%s on %s: %s",
            type(exc).__name__,
            request.url.path,
            exc,
            exc_info=rule.exc is Exception,
        )
    return problem(request, rule.status, rule.slug, rule.title, detail, headers, errors or None)


def wire_answer(exc: Exception) -> bytes:
    """The whole HTTP/1.1 answer for a request refused by the protocol, before any route (so
    no `instance`); the connection is closed after it."""
    rule = rule_for(exc)
    body = json.dumps(
        {
            "type": f"urn:cubeprobe:problem:{rule.slug}",
            "title": rule.title,
            "status": rule.status,
            "detail": rule.public or str(exc),
        }
    ).encode()
    head = (
        f"HTTP/1.1 {rule.status} {HTTPStatus(rule.status).phrase}\r\n"
        f"content-type: {PROBLEM_TYPE}\r\ncache-control: no-store\r\nconnection: close\r\n"
        f"content-length: {len(body)}\r\n\r\n"
    )
    return head.encode("ascii") + body


def install_error_handlers(app: FastAPI) -> None:
    for rule in ERROR_TABLE:
        app.add_exception_handler(rule.exc, handle)  # type: ignore[arg-type]
