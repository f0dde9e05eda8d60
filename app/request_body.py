"""request -> validate: read the body within its byte limit, check its type, parse and
validate it into a RenderRequest plus its cache key."""

from __future__ import annotations

import asyncio

from pydantic import ValidationError
from starlette.requests import ClientDisconnect, Request

from renderer.cache_key import cache_key
from renderer.limits import RenderLimits
from renderer.request import RenderRequest
from renderer.validate import validate_request

# Past this many bytes, validation moves off the event loop so /healthz stays quick.
_INLINE_VALIDATE_BYTES = 256 * 1024
# A too-large body is still read (and dropped) up to this much, so the client can read our
# 413 instead of seeing its upload reset; beyond it the connection is simply closed.
_DRAIN_BYTES = 64 << 20


class BodyTooLarge(Exception):
    def __init__(self, limit: int) -> None:
        super().__init__(f"the request body exceeds the limit of {limit} bytes")


class UnsupportedMediaType(Exception):
    def __init__(self, got: str | None) -> None:
        super().__init__(
            f"send the request as Content-Type: application/json (got {got or 'none'})"
        )


class MalformedJSON(Exception):
    def __init__(self, msg: str) -> None:
        super().__init__(f"body: invalid JSON: {msg}")


def is_json_type(content_type: str | None) -> bool:
    if not content_type:
        return False
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (
        media.startswith("application/") and media.endswith("+json")
    )


async def read_body(request: Request, limit: int) -> bytes:
    """The whole body, or BodyTooLarge as soon as it passes `limit` bytes."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        await _drain(request, 0)
        raise BodyTooLarge(limit)
    chunks: list[bytes] = []
    size = 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            await _drain(request, size)
            raise BodyTooLarge(limit)
        chunks.append(chunk)
    return b"".join(chunks)


async def drain(request: Request, seen: int) -> None:
    """Read and drop the rest of a refused body (up to _DRAIN_BYTES), so the client gets
    to read the answer instead of seeing its upload reset."""
    await _drain(request, seen)


async def _drain(request: Request, seen: int) -> None:
    try:
        async for chunk in request.stream():
            seen += len(chunk)
            if seen > _DRAIN_BYTES:
                return
    except (ClientDisconnect, RuntimeError):
        return


def parse_request(body: bytes, limits: RenderLimits) -> tuple[RenderRequest, str]:
    """Validated request and its cache key; MalformedJSON or pydantic's ValidationError."""
    try:
        req = validate_request(body, limits)
    except ValidationError as exc:
        bad_json = [e for e in exc.errors() if e["type"] == "json_invalid"]
        if bad_json:
            raise MalformedJSON(bad_json[0]["msg"].removeprefix("Invalid JSON: ")) from None
        raise
    return req, cache_key(req)


async def read_render_request(
    request: Request, max_body_bytes: int, limits: RenderLimits
) -> tuple[RenderRequest, str]:
    if not is_json_type(request.headers.get("content-type")):
        raise UnsupportedMediaType(request.headers.get("content-type"))
    body = await read_body(request, max_body_bytes)
    if len(body) <= _INLINE_VALIDATE_BYTES:
        return parse_request(body, limits)
    return await asyncio.to_thread(parse_request, body, limits)
