"""The replica pushes render tasks itself (app/scaleout/publish.py): the envelope it
writes is the one Celery's own send_task writes through kombu, field by field. Every other
test in this folder has real Celery workers consume it."""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

from app.scaleout.celery_app import TASK, make_celery
from app.scaleout.publish import task_envelope

from .conftest import run_redis

# Fields that may differ and why: a fresh tag per message; send_task names the sending
# thread for RPC replies (unused: there is no result backend on a replica) and copies its
# repr options into the properties; it leaves ignore_result unset where we say False.
MAY_DIFFER = {
    ("properties", "delivery_tag"),
    ("properties", "reply_to"),
    ("properties", "argsrepr"),
    ("properties", "kwargsrepr"),
    ("headers", "ignore_result"),
}


def _flat(value: Any, path: tuple[str, ...] = ()) -> dict[tuple[str, ...], Any]:
    if isinstance(value, dict):
        out: dict[tuple[str, ...], Any] = {}
        for k, v in value.items():
            out.update(_flat(v, (*path, k)))
        return out
    return {path: value}


def test_the_envelope_is_what_send_task_writes(tmp_path: Path) -> None:
    with run_redis(tmp_path) as r:
        celery = make_celery(r.url, 30.0, results=False)
        args = ['{"size": 8, "scene": {"objects": []}}', "k" * 64]
        kwargs = {"reply": "cubeprobe:done:abc", "staged_body": True}
        celery.send_task(
            TASK, args=args, kwargs=kwargs, task_id="t1", queue="batch", exchange="",
            routing_key="batch", time_limit=30.0, retry=False, argsrepr="", kwargsrepr="",
        )  # fmt: skip
        theirs = json.loads(r.client().lpop("batch"))
        ours = json.loads(task_envelope(celery, "t1", args, kwargs, "batch", 30.0))
    assert json.loads(base64.b64decode(ours["body"]))[:2] == [args, kwargs]
    a, b = _flat(theirs), _flat(ours)
    differ = {k for k in a.keys() | b.keys() if a.get(k, "absent") != b.get(k, "absent")}
    assert differ <= MAY_DIFFER, {k: (a.get(k), b.get(k)) for k in differ - MAY_DIFFER}
    assert ours["properties"]["delivery_info"] == {"exchange": "", "routing_key": "batch"}
