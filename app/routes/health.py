"""GET /healthz (alive) and GET /readyz (a GL context is ready and the queue has room).

Both only read in-memory state: they never wait on a render, a lock held across one, or I/O.
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from ..context import context
from ..models import Health, QueueState, Readiness, WorkerState

router = APIRouter(tags=["operations"])


@router.get(
    "/healthz",
    operation_id="healthz",
    summary="Liveness",
    description="Answers at once while the process runs, however busy the workers are.",
    response_model=Health,
)
async def healthz() -> JSONResponse:
    return JSONResponse({"status": "ok"}, headers={"Cache-Control": "no-store"})


@router.get(
    "/readyz",
    operation_id="readyz",
    summary="Readiness",
    description="200 when a worker holds a GL context and the interactive queue has room; "
    "503 (same body) otherwise. Reports the GL renderer string (llvmpipe or the GPU).",
    response_model=Readiness,
    responses={503: {"model": Readiness, "description": "Not ready: no GL worker, or queue full."}},
)
async def readyz(request: Request) -> JSONResponse:
    status = context(request).service.executor.status()
    workers = [WorkerState(**vars(w)) for w in status.workers]
    renderer = next((w.renderer for w in workers if w.renderer), None)
    dependencies = dict(status.dependencies)
    shared = getattr(context(request).service.store, "shared", None)
    if shared is not None:  # the shared tier's state after its last operation
        dependencies["shared_cache"] = "down" if shared.down else "up"
    body = Readiness(
        status="ready" if status.ready else "not ready",
        renderer=renderer,
        workers=workers,
        dependencies=dependencies or None,
        queue=QueueState(
            interactive=status.queued["interactive"],
            batch=status.queued["batch"],
            interactive_capacity=status.capacity["interactive"],
            batch_capacity=status.capacity["batch"],
        ),
    )
    return JSONResponse(
        body.model_dump(exclude={"dependencies"} if not dependencies else None),
        status_code=200 if status.ready else 503,
        headers={"Cache-Control": "no-store"},
    )
