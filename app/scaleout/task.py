"""The render task that `cubeprobe worker` runs (the worker's side of celery_app.py), one
function per concern: the delivery count before the render, the render and how its failures
are answered, and the announcement after it. The pool process's state is process.py's.

The task never returns result bytes: it writes the entry into the shared Redis tier under
the cache key and returns metadata, which it also publishes on the sending replica's channel
(`reply`). It counts its deliveries in Redis, so a request that killed the process on both
of its deliveries is refused on the third instead of being retried forever. A task whose
result is in the shared tier already (the other copy of a promoted batch job) returns at once.

Inputs that are not in the task (inputs.py): a request over INLINE_BYTES comes
as its summary and `staged_body`, its body read from Redis in the task's first pipeline and
expanded here with `full()`, as the local pool's worker does; uploaded scenes and images are
read from Redis through RedisInputSource into the process's scene and image caches. An input
not found there is answered `missing` (the replica stages it again and resends); a file the
importer refuses, `refused` with the request field (422, as from the local pool).
"""

from __future__ import annotations

import json
import logging
import signal
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .celery_app import DELIVERIES, DONE, MAX_DELIVERIES, QUEUES, TASK
from .process import ProcessState, WorkerConfig

if TYPE_CHECKING:
    from celery import Celery

    from renderer.request import RenderRequest

    from ..store.base import StoredResult

log = logging.getLogger("cubeprobe.worker")

_config: WorkerConfig | None = None
_state: ProcessState | None = None


def install_worker(app: Celery, config: WorkerConfig) -> None:
    """Register the render task and the per-process start-up on `app` (worker side)."""
    from celery.signals import worker_process_init, worker_process_shutdown

    global _config
    _config = config

    @worker_process_init.connect(weak=False)
    def _init(**_: Any) -> None:
        global _state
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process decides when to stop
        assert _config is not None
        _state = ProcessState(_config)

    @worker_process_shutdown.connect(weak=False)
    def _shutdown(**_: Any) -> None:
        if _state is not None:
            try:
                _state.forget()
            except Exception:
                pass

    app.task(name=TASK, bind=True)(render_task)


def render_task(
    self: Any,
    request_json: str,
    key: str,
    reply: str | None = None,
    staged_body: bool = False,
    promoted: bool = False,
) -> dict[str, Any]:
    """Render one request and store it in the shared tier; returns metadata only.
    `staged_body`: `request_json` is a summary, its body is in Redis (inputs.py).
    `promoted`: the interactive copy of a batch task (promotion.py)."""
    state = _state
    if state is None:  # worker_process_init did not run (a solo pool)
        return {"status": "unavailable", "message": "this worker process has no GL context"}
    if state.state == "failed":
        return {"status": "unavailable", "message": state.error}
    state.state = "busy"
    state.beat_now()
    delivery = count_delivery(state, self.request, key, staged_body, promoted)
    done: dict[str, Any] | None = None  # what the task returns; None while it raises
    result: StoredResult | None = None
    try:
        done, result = _outcome(state, delivery, request_json, key, self.request.id)
        return done
    finally:
        _announce(state, self.request.id, key, reply, result, done)


@dataclass(frozen=True)
class Delivery:
    number: int = 1  # this delivery's number, the first one included
    stored: bool = False  # the result is in the shared tier already
    body: bytes | None = None  # the staged body (with `staged_body`); None: gone
    staged: bool = False  # the task's request is a summary of `body`


def count_delivery(
    state: ProcessState, request: Any, key: str, staged_body: bool, promoted: bool
) -> Delivery:
    """A pipeline before the render counts the delivery, sees whether the result is stored
    already and reads a staged body. A plain interactive task skips it on its first
    delivery, where neither can be so (only a promoted job has two copies, and kombu marks a
    message it puts back after a death `redelivered`); on a redelivery the pipeline counts
    that first delivery too."""
    from ..store.redis_tier import PREFIX
    from .inputs import BODY, input_key

    info = request.delivery_info or {}
    counted = staged_body or promoted or info.get("routing_key") == QUEUES[1]
    if not (counted or info.get("redelivered")):
        return Delivery()
    with state.redis.pipeline(transaction=False) as pipe:
        if not counted:  # its first delivery went uncounted: count it now
            pipe.set(DELIVERIES + request.id, 1, nx=True, ex=3600)
        pipe.incr(DELIVERIES + request.id)
        pipe.expire(DELIVERIES + request.id, 3600)
        pipe.exists(PREFIX + key)
        if staged_body:
            pipe.get(input_key(BODY, key))
        replies = pipe.execute()[0 if counted else 1 :]
    body = replies[3] if staged_body else None
    return Delivery(int(replies[0]), bool(replies[2]), body, staged_body)


Outcome = tuple[dict[str, Any], "StoredResult | None"]


def _outcome(
    state: ProcessState, delivery: Delivery, request_json: str, key: str, task_id: str
) -> Outcome:
    """What this delivery answers: the result stored already, poison, a missing body, or
    the render's own outcome."""
    from renderer.request import RenderRequest

    from .inputs import BODY

    if delivery.stored:  # the other copy of a promoted job rendered it: nothing to do
        return {"status": "ok", "key": key, "render_ms": 0.0, "encode_ms": 0.0,
                "pid": state.pid, "delivery": delivery.number, "stored": True}, None  # fmt: skip
    if delivery.number > MAX_DELIVERIES:
        log.error("task %s killed its worker on every delivery; refused", task_id)
        return {"status": "poison", "deliveries": delivery.number - 1}, None
    req = RenderRequest.model_validate_json(request_json)
    if delivery.staged:
        if delivery.body is None:  # gone from Redis since the replica put it there
            return {"status": "missing", "kind": BODY, "id": key}, None
        req = req.summary(delivery.body).full()  # the body is parsed here, not on the replica
    return _render(state, req, key, delivery.number)


def _render(state: ProcessState, req: RenderRequest, key: str, delivery: int) -> Outcome:
    """Render `req`; a failure is answered as the local pool answers it."""
    from renderer.gltf.model import GltfError
    from renderer.images import ImageError
    from renderer.pipeline import ImageNotFound, SceneNotFound, render_request

    from ..respond import rendered_result
    from .inputs import FIELDS, IMAGE, SCENE

    state.scenes.missing = state.images.missing = None
    try:
        out = render_request(req, state.scenes, state.images, key=key)
    except (SceneNotFound, ImageNotFound) as exc:
        kind = SCENE if isinstance(exc, SceneNotFound) else IMAGE
        source = state.scenes if kind == SCENE else state.images
        if source.missing is not None:  # staged, then gone: the replica stages it again
            return {"status": "missing", "kind": kind, "id": source.missing}, None
        return {"status": "refused", "field": FIELDS[kind], "message": exc.message}, None
    except ImageError as exc:
        return {"status": "refused", "field": FIELDS[IMAGE], "message": exc.message}, None
    except GltfError as exc:
        return {"status": "refused", "field": f"{FIELDS[SCENE]}: {exc.path}",
                "message": exc.message}, None  # fmt: skip
    except Exception as exc:
        return {"status": "error", "message": f"{type(exc).__name__}: {exc}"}, None
    result = rendered_result(req, key, out.data, out.render_ms, out.encode_ms)
    state.renders += 1
    return {"status": "ok", "key": key, "render_ms": out.render_ms,
            "encode_ms": out.encode_ms, "pid": state.pid, "delivery": delivery}, result  # fmt: skip


def _announce(
    state: ProcessState,
    task_id: str,
    key: str,
    reply: str | None,
    result: StoredResult | None,
    done: dict[str, Any] | None,
) -> None:
    """A pipeline after the render stores the result, marks the process ready and announces
    the metadata on `reply` (the replica's channel; without one, on `cubeprobe:done:<id>`)."""
    state.state = "ready"
    with state.redis.pipeline(transaction=False) as pipe:
        if result is not None:
            state.tier.put(key, result, pipe)
        state.publish(pipe)
        if done is not None:  # interrupted (time limit, shutdown): Celery's record says
            # the waiting replica hears of it now, before Celery stores the same metadata
            if reply is not None:
                pipe.publish(reply, json.dumps({"id": task_id, "result": done}))
            else:
                pipe.publish(DONE + task_id, json.dumps(done))
        pipe.execute()
