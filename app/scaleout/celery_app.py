"""The Celery app both sides share: its queues, its settings, the task's name and the Redis
keys the replicas and the workers agree on. The worker's side (each pool process's state and
the render task) is task.py.

Workers consume `interactive` before `batch` (kombu's "priority" queue order: each fetch
tries the queues in the order given), hold one task per process (prefetch 1), acknowledge
late and requeue a task whose process died (so it is delivered again), kill a render that
passes its hard time limit (the render deadline), and replace a process after
`recycle_after` tasks.

Only workers store Celery's result records (the replicas' sweep reads them with MGET): a
replica's app has no result backend, which would subscribe to every task's record.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from kombu import Queue

if TYPE_CHECKING:
    from celery import Celery

TASK = "cubeprobe.render"
QUEUES = ("interactive", "batch")  # the order workers take them in
MAX_DELIVERIES = 2
DELIVERIES = "cubeprobe:deliveries:"
DONE = "cubeprobe:done:"  # + a replica id: its channel, where tasks announce their end
REGISTRY = "cubeprobe:worker:"  # one key per live pool process, refreshed by a heartbeat
HEARTBEAT_S = 1.0
REGISTRY_TTL_MS = 3000  # a killed process drops out of /readyz within this


def make_celery(
    broker_url: str, deadline_s: float, recycle_after: int = 1000, results: bool = True
) -> Celery:
    """The app; `results=False` for a replica, which sends tasks and reads no records."""
    from celery import Celery

    backend = broker_url if results else "disabled"
    app = Celery("cubeprobe", broker=broker_url, backend=backend, set_as_current=False)
    app.conf.update(
        task_queues=[Queue(name, routing_key=name) for name in QUEUES],
        task_default_queue="interactive",
        task_serializer="json",
        result_serializer="json",
        accept_content=["json"],
        result_accept_content=["json"],
        result_expires=600,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_time_limit=deadline_s,
        worker_max_tasks_per_child=recycle_after,
        worker_hijack_root_logger=False,
        broker_connection_retry_on_startup=True,
        broker_connection_timeout=2,
        task_publish_retry=False,
        broker_transport_options={
            "queue_order_strategy": "priority",
            # a task unacknowledged this long is delivered again; longer than any render can
            # run, as it is killed at the deadline. Only a backstop: a lost machine's tasks are
            # put back by the replicas' reaper once their task leases expire (reaper.py)
            "visibility_timeout": int(deadline_s * 2 + 60),
            "socket_connect_timeout": 2,
        },
        redis_socket_connect_timeout=2,
        worker_send_task_events=False,
    )
    return app
