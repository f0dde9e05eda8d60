"""Fast path for the hottest request: a plain GET/HEAD of a stored result held in memory.

FastAPI's routing, parameter parsing and dependencies cost more per request than sending a
few hundred KB over loopback, and the speed goal is measured against nginx serving the same
file. So a plain read that the memory tier can answer is answered here, with the same
headers (respond.file_response); anything else (Range, If-None-Match, If-Range, protected
reads, a disk-only or missing entry) goes on to the routes in routes/cubemap.py, unchanged.
It sits inside AccessLog and SecurityHeaders, so logs, metrics and headers are the same;
the counter `cubeprobe_fast_reads_total` and the log field `fast_read` show that it was taken.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from starlette.types import ASGIApp, Receive, Scope, Send

from ..context import AppContext
from ..respond import file_response

_PATH = re.compile(r"^/cubemap/([0-9a-f]{64})\.(png|ktx2|dds|zip)$")
# Conditional, partial and cross-origin requests take the full stack (CORS lives there).
_FALL_THROUGH = (b"range", b"if-range", b"if-none-match", b"origin")


@dataclass(frozen=True)
class _Route:
    path: str = "/cubemap/{key}.{ext}"  # the route template AccessLog labels metrics with


_ROUTE = _Route()


class FastReads:
    def __init__(self, app: ASGIApp, ctx: AppContext) -> None:
        self.app = app
        self.ctx = ctx

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and scope["method"] in ("GET", "HEAD"):
            match = _PATH.match(scope["path"])
            if match and not self.ctx.api_keys.protect_reads:
                if not any(name in _FALL_THROUGH for name, _ in scope["headers"]):
                    key, ext = match.groups()
                    result = self.ctx.service.store.peek(key)
                    if result is not None and result.extension == ext:
                        scope["route"] = _ROUTE
                        scope.setdefault("state", {}).setdefault("log_fields", {}).update(
                            key=key, cache="hit", fast_read=True
                        )
                        self.ctx.metrics.fast_reads.inc()
                        head = scope["method"] == "HEAD"
                        await file_response(key, result, "hit", head=head)(scope, receive, send)
                        return
        await self.app(scope, receive, send)
