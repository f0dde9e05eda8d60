"""POST /batches, GET /batches/{id}, GET .../events (SSE), GET .../archive (ZIP), DELETE.

Thin: the work is in app/batches/ (see its package docstring). Failures are exceptions that
app/http/errors.py's table turns into problem+json, as for POST /cubemap.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Query, Request
from fastapi.responses import JSONResponse, StreamingResponse

from ..batches import views
from ..batches.models import BatchCounts, BatchLinks, BatchPage
from ..batches.service import BatchService
from ..context import note
from ..http.auth import require_key
from ..http.request_body import body_reader
from ..openapi_spec import problem_responses

router = APIRouter(tags=["batches"], dependencies=[Depends(require_key)])

_ID_EXAMPLE = "9f86d081884c7d659a2feaa0c55ad015"
BatchId = Annotated[
    str, Path(pattern=r"^[0-9a-f]{32}$", description="Batch id.", examples=[_ID_EXAMPLE])
]
MAX_OFFSET = 1_000_000_000
_NO_STORE = {"Cache-Control": "no-store"}


def batches(request: Request) -> BatchService:
    service: BatchService = request.app.state.batches
    return service


_GRID_EXAMPLE = {"min": [-4, 1, -4], "max": [4, 2, 4], "count": [3, 2, 2]}
_BATCH_BODY = {
    "requestBody": {
        "required": True,
        "description": "One scene, shared request fields, and `probes` or a `grid` of positions "
        "(limits: CUBEPROBE_BATCH_MAX_ITEMS, CUBEPROBE_BATCH_MAX_OUTPUT_BYTES).",
        "content": {
            "application/json": {
                "schema": {
                    "type": "object",
                    "additionalProperties": False,
                    "required": ["scene"],
                    # Exactly one of them: a body with both, or neither, is a 422.
                    "oneOf": [{"required": ["probes"]}, {"required": ["grid"]}],
                    "description": "A batch: every item is `defaults` + `scene` + its position "
                    "and overrides, validated like a POST /cubemap body.",
                    "properties": {
                        "scene": {"$ref": "#/components/schemas/Scene"},
                        "defaults": {
                            "type": "object",
                            "description": "Request fields for every item (not scene/position).",
                            "examples": [{"size": 128, "format": "ktx2", "mipmaps": True}],
                        },
                        "probes": {
                            "type": "array",
                            "description": "Probe positions with optional per-probe overrides "
                            "and names (not with `grid`).",
                            "items": {"type": "object", "required": ["position"]},
                            "examples": [[{"position": [0, 1.5, 0], "name": "hall"}]],
                        },
                        "grid": {
                            "type": "object",
                            "description": "Instead of probes (not with them): count[i] "
                            "positions spread evenly from min to max on each axis.",
                            "examples": [_GRID_EXAMPLE],
                        },
                    },
                },
                "examples": {
                    "grid": {
                        "summary": "A 3x2x2 grid of 64-texel probes",
                        "value": {
                            "scene": {"objects": [{"type": "plane"}]},
                            "defaults": {"size": 64},
                            "grid": _GRID_EXAMPLE,
                        },
                    }
                },
            }
        },
    }
}


@router.post(
    "/batches",
    openapi_extra=_BATCH_BODY,
    responses=problem_responses(400, 401, 408, 413, 415, 422, 503),
    operation_id="createBatch",
    summary="Submit a batch of probes of one scene",
    description="Validates every item like POST /cubemap (an invalid item rejects the whole "
    "batch, naming it: `probes[7].size`), stores the batch and answers 202 at once; items "
    "render in the background at batch priority and fill the same cache.",
    status_code=202,
    response_model=BatchLinks,
)
async def create_batch(request: Request) -> JSONResponse:
    # Validation runs inside the reader's block, so it counts against the body budget.
    reader = body_reader(request)
    async with reader.body(request) as body:
        row = await batches(request).create_from_body(body, reader.pool)
    note(request, batch=row.id, items=row.total)
    links = views.urls(row.id)
    return JSONResponse(
        {"id": row.id, "total": row.total, "status": row.status, **links},
        status_code=202,
        headers={"Location": links["status_url"], **_NO_STORE},
    )


@router.get(
    "/batches/{batch_id}",
    operation_id="getBatch",
    responses=problem_responses(401, 404, 422, 503),
    summary="A batch's state and a page of its items",
    description="Counts by state and the items from `offset` (index order), at most `limit`.",
    response_model=BatchPage,
)
async def get_batch(
    request: Request,
    batch_id: BatchId,
    # Bounded like limit: SQLite's integers stop at 2^63 - 1 (a larger offset was a 500).
    offset: Annotated[
        int, Query(ge=0, le=MAX_OFFSET, description="First item index.", examples=[0])
    ] = 0,
    limit: Annotated[
        int | None, Query(ge=0, le=10_000, description="Most items.", examples=[100])
    ] = None,
) -> JSONResponse:
    service = batches(request)
    limit = service.settings.batch_page_size if limit is None else limit
    row, items = await service.page(batch_id, offset, limit)
    end = offset + limit
    next_url = (
        f"/batches/{batch_id}?offset={end}&limit={limit}" if limit and end < row.total else None
    )
    body = {
        **views.counts(row),
        "offset": offset,
        "limit": limit,
        "next": next_url,
        "items": [views.item(i) for i in items],
    }
    return JSONResponse(body, headers=_NO_STORE)


@router.get(
    "/batches/{batch_id}/events",
    operation_id="batchEvents",
    responses=problem_responses(401, 404, 422, 503),
    summary="Progress as Server-Sent Events",
    description="`event: progress` with the counts (and the item that just finished) until "
    "`event: end`; heartbeat comments in between.",
    response_class=StreamingResponse,
)
async def batch_events(request: Request, batch_id: BatchId) -> StreamingResponse:
    stream = await batches(request).events(batch_id)
    headers = {**_NO_STORE, "X-Accel-Buffering": "no"}  # proxies must not buffer the stream
    return StreamingResponse(stream, media_type="text/event-stream", headers=headers)


@router.get(
    "/batches/{batch_id}/archive",
    operation_id="batchArchive",
    responses=problem_responses(401, 404, 422, 503),
    summary="ZIP of the finished items and manifest.json",
    description="Streamed member by member: files `{index:05d}-{name}.{ext}` in index order, "
    "then manifest.json (per probe: name, position, file, key, size, format, seam and the "
    "lookup correction, conventions version).",
    response_class=StreamingResponse,
)
async def batch_archive(request: Request, batch_id: BatchId) -> StreamingResponse:
    stream = await batches(request).archive(batch_id)
    headers = {
        **_NO_STORE,
        "Content-Disposition": f'attachment; filename="batch-{batch_id}.zip"',
    }
    return StreamingResponse(stream, media_type="application/zip", headers=headers)


@router.delete(
    "/batches/{batch_id}",
    operation_id="cancelBatch",
    responses=problem_responses(401, 404, 422, 503),
    summary="Cancel the items that have not started",
    description="Items already rendering finish and stay in the archive; the batch ends "
    "'cancelled'. Cancelling an ended batch changes nothing.",
    response_model=BatchCounts,
)
async def cancel_batch(request: Request, batch_id: BatchId) -> JSONResponse:
    row = await batches(request).cancel(batch_id)
    return JSONResponse(views.counts(row), headers=_NO_STORE)
