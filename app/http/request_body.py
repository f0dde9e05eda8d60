"""request -> validate: the ONE reader of JSON request bodies (POST /cubemap, POST /batches).

Every JSON route gets the same answers: the media type is checked (415), the body is read
within its byte limit (413), within the body deadline (408) and within the server-wide
budget of bytes being read and validated at once (503 + Retry-After), then parsed by the
one parser (`renderer.request.parse_json`, 400 for anything that is not UTF-8 JSON).
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from starlette.requests import ClientDisconnect, Request

from renderer.cache_key import cache_key
from renderer.limits import RenderLimits
from renderer.request import InvalidJSON, RenderRequest, parse_json
from renderer.validate import validate_request

from ..validation_pool import ValidationPool, rebuild_error, summarize

# Past this many bytes a body is parsed off the event loop (in a process for /cubemap).
INLINE_BYTES = 256 * 1024
# A refused body is still read (and dropped) up to this much, so the client can read our
# answer instead of seeing its upload reset; beyond it the connection is simply closed.
_DRAIN_BYTES = 64 << 20


class BodyTooLarge(Exception):
    def __init__(self, limit: int) -> None:
        super().__init__(f"the request body exceeds the limit of {limit} bytes")


def refused_unread(exc: Exception) -> Exception:
    """`exc` answered from the header, its body unread: the connection cannot be reused
    (server_protocol.py lingers so the client still reads the answer)."""
    exc.headers = {"Connection": "close"}  # type: ignore[attr-defined]
    return exc


def declared_length(request: Request) -> int | None:
    declared = request.headers.get("content-length")
    return int(declared) if declared is not None and declared.isdigit() else None


class BodyTimeout(Exception):
    def __init__(self, seconds: float) -> None:
        super().__init__(f"the request body did not arrive within {seconds:g} s")
        self.headers = {"Connection": "close"}


class ServerBusy(Exception):
    def __init__(self) -> None:
        super().__init__(
            "too many request bytes are being received and validated at once "
            "(CUBEPROBE_MAX_INFLIGHT_BODY_BYTES); retry after Retry-After seconds"
        )
        # The body is not read (that is the point): the connection cannot be reused.
        self.headers = {"Connection": "close"}


class UnsupportedMediaType(Exception):
    def __init__(self, got: str | None) -> None:
        super().__init__(
            f"send the request as Content-Type: application/json (got {got or 'none'})"
        )


class MalformedJSON(Exception):
    def __init__(self, msg: str) -> None:
        super().__init__(f"body: invalid JSON: {msg}")


class BodyBudget:
    """Bytes of request bodies held at once, all requests together. Used from the event
    loop only, so a plain counter needs no lock."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.used = 0

    def take(self, n: int) -> None:
        if self.used + n > self.limit:
            raise ServerBusy()
        self.used += n

    def give(self, n: int) -> None:
        self.used -= n


class BodyReader:
    """What the routes call; one per app (`app.state.body_reader`)."""

    def __init__(
        self, max_body_bytes: int, budget_bytes: int, timeout_s: float, processes: int
    ) -> None:
        self.max_body_bytes = max_body_bytes
        self.timeout_s = timeout_s
        self.budget = BodyBudget(budget_bytes)
        self.pool = ValidationPool(processes)

    @asynccontextmanager
    async def body(self, request: Request) -> AsyncIterator[bytes]:
        """The body's bytes, counted against the budget until the block ends."""
        if not is_json_type(request.headers.get("content-type")):
            raise UnsupportedMediaType(request.headers.get("content-type"))
        held = 0
        try:
            try:
                async with asyncio.timeout(self.timeout_s):
                    body, held = await self._read(request)
            except TimeoutError:
                raise BodyTimeout(self.timeout_s) from None
            yield body
        finally:
            self.budget.give(held)

    async def _read(self, request: Request) -> tuple[bytes, int]:
        limit = self.max_body_bytes
        expected = declared_length(request)
        if expected is not None and expected > limit:
            # Refused from the header, at once: no waiting for a body that may never come.
            raise refused_unread(BodyTooLarge(limit))
        held = 0
        try:
            if expected is not None:  # reserve it all at once: refuse before reading
                self.budget.take(expected)
                held = expected
            # One buffer, grown in place: no list of chunks joined into a second copy.
            buf = bytearray()
            async for chunk in request.stream():
                if len(buf) + len(chunk) > limit:
                    await _drain(request, len(buf) + len(chunk))
                    raise BodyTooLarge(limit)
                if len(buf) + len(chunk) > held:
                    self.budget.take(len(buf) + len(chunk) - held)
                    held = len(buf) + len(chunk)
                buf += chunk
        except BaseException:
            self.budget.give(held)
            raise
        return bytes(buf), held

    async def render_request(
        self, request: Request, limits: RenderLimits
    ) -> tuple[RenderRequest, str]:
        """The validated request (a summary for big bodies) and its cache key."""
        async with self.body(request) as body:
            if len(body) <= INLINE_BYTES:
                return parse_request(body, limits)
            status, value = await self.pool.run(summarize, body, limits)
        if status == "malformed":
            raise MalformedJSON(value)
        if status == "invalid":
            raise rebuild_error(value)
        summary, key = value
        return summary, key

    def stop(self) -> None:
        self.pool.stop()


def is_json_type(content_type: str | None) -> bool:
    if not content_type:
        return False
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (
        media.startswith("application/") and media.endswith("+json")
    )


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


def parse_document(body: bytes) -> Any:
    try:
        return parse_json(body)
    except InvalidJSON as exc:
        raise MalformedJSON(str(exc)) from None


def parse_request(body: bytes, limits: RenderLimits) -> tuple[RenderRequest, str]:
    """Validated request and its cache key; MalformedJSON or pydantic's ValidationError."""
    req = validate_request(parse_document(body), limits)
    return req, cache_key(req)


def body_reader(request: Request) -> BodyReader:
    reader: BodyReader = request.app.state.body_reader
    return reader
