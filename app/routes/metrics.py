"""GET /metrics: Prometheus text exposition of this app instance's registry."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import Response

from ..context import context
from ..metrics import CONTENT_TYPE

router = APIRouter(tags=["operations"])


@router.get(
    "/metrics",
    operation_id="metrics",
    summary="Prometheus metrics",
    description="Requests by route and status, renders by outcome, render seconds by size, "
    "cache hits/misses/bytes/evictions per tier, queue depth, worker restarts.",
    response_class=Response,
    responses={
        200: {
            "description": "Prometheus text format 0.0.4.",
            "content": {
                "text/plain": {
                    "schema": {"type": "string"},
                    "example": 'cubeprobe_renders_total{outcome="ok"} 3.0\n',
                }
            },
        }
    },
)
async def metrics(request: Request) -> Response:
    return Response(context(request).metrics.exposition(), media_type=CONTENT_TYPE)
