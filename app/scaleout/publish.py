"""Render tasks pushed onto the Redis queues from the replica's event loop, not a thread.

Celery's send_task is synchronous (kombu's Redis transport), so the replica ran it in a
thread: the hop and the producer's machinery cost 1 to 2 ms of each remote miss on this
2-core machine, the largest part of the remote path's own cost. Celery still writes the task
message (`app.amqp.create_task_message`, its protocol 2); here it is wrapped in kombu's
Redis envelope and pushed with the replica's asyncio client. Hand-written because kombu has
no asyncio producer. The envelope is kombu's wire format, which every kombu must read from
Redis; tests/scaleout/test_publish.py checks it against what send_task writes, and every
scale-out test has real Celery workers consume it.
"""

from __future__ import annotations

import base64
import uuid
from typing import TYPE_CHECKING, Any

from .celery_app import TASK

if TYPE_CHECKING:
    from celery import Celery


def task_envelope(
    celery: Celery,
    task_id: str,
    args: list[Any],
    kwargs: dict[str, Any],
    queue: str,
    time_limit: float,
) -> str:
    """The JSON text kombu's Redis transport would LPUSH onto `queue` for this task (sent
    through the default exchange, at the default priority: the list is named `queue`)."""
    from kombu.serialization import dumps
    from kombu.utils.json import dumps as json_dumps

    # argsrepr/kwargsrepr: Celery would otherwise saferepr the whole request for its logs
    headers, properties, body, _ = celery.amqp.create_task_message(
        task_id, TASK, args, kwargs, time_limit=time_limit, argsrepr="", kwargsrepr=""
    )
    content_type, content_encoding, data = dumps(body, serializer="json")
    raw = data.encode(content_encoding) if isinstance(data, str) else data
    properties.update(
        delivery_mode=2,  # persistent, as Celery's default
        delivery_info={"exchange": "", "routing_key": queue},
        priority=0,
        body_encoding="base64",
        delivery_tag=str(uuid.uuid4()),
    )
    envelope = {
        "body": base64.b64encode(raw).decode("ascii"),
        "content-encoding": content_encoding,
        "content-type": content_type,
        "headers": headers,
        "properties": properties,
    }
    return str(json_dumps(envelope))
