"""`cubeprobe worker`: a Celery worker (prefork pool) that renders for `cubeprobe serve`."""

from __future__ import annotations

import argparse
import os
import socket
import sys
from typing import Any

from pydantic import ValidationError


def add_worker_parser(sub: Any) -> None:
    worker = sub.add_parser(
        "worker",
        help="run render workers for remote `cubeprobe serve` replicas (Celery + Redis)",
        description="A Celery worker: --concurrency processes, each with its own GL context, "
        "taking interactive renders before batch ones. Also reads CUBEPROBE_RENDER_DEADLINE_S, "
        "CUBEPROBE_RECYCLE_AFTER, CUBEPROBE_TASK_LEASE_S, CUBEPROBE_SHARED_CACHE_BYTES, "
        "CUBEPROBE_INPUT_TTL_S and the worker scene and image cache sizes (docs/scaleout.md).",
    )
    worker.add_argument("--broker", help="redis://host:port/db (CUBEPROBE_BROKER_URL)")
    worker.add_argument(
        "--shared-cache", help="Redis of the shared result tier (default: the broker)"
    )
    worker.add_argument(
        "--concurrency", type=int, default=0, help="render processes (default: cores)"
    )
    worker.add_argument(
        "--egl-device",
        type=int,
        help="EGL device index every process renders on (sets GLCONTEXT_DEVICE_INDEX)",
    )
    worker.add_argument("--name", help="Celery node name (default: cubeprobe@HOSTNAME-PID)")
    worker.add_argument(
        "--log-level", default="info", choices=["debug", "info", "warning", "error"]
    )
    worker.set_defaults(func=run_worker)


def run_worker(args: argparse.Namespace) -> int:
    from ..setting_names import refuse_unknown
    from ..settings import ServiceSettings, default_workers, setting_errors

    if refuse_unknown("worker"):
        return 2
    overrides: dict[str, Any] = {"workers": 1}
    if args.broker:
        overrides["broker_url"] = args.broker
    if args.shared_cache:
        overrides["shared_cache_url"] = args.shared_cache
    try:
        settings = ServiceSettings(**overrides)
    except ValidationError as exc:
        for line in setting_errors(exc):
            print(f"cubeprobe worker: invalid setting {line}", file=sys.stderr)
        return 2
    if not settings.broker_url:
        print("cubeprobe worker: --broker or CUBEPROBE_BROKER_URL is required", file=sys.stderr)
        return 2
    try:
        from .celery_app import QUEUES, make_celery
        from .process import WorkerConfig, preload_renderer
        from .task import install_worker
        from .task_lease import install_leases
    except ImportError as exc:
        print(f"cubeprobe worker: {exc}; install the 'scale' extra", file=sys.stderr)
        return 2
    if args.egl_device is not None:  # glcontext reads it when each process creates its context
        os.environ["GLCONTEXT_DEVICE_INDEX"] = str(args.egl_device)
    config = WorkerConfig(
        shared_url=settings.shared_cache_url or settings.broker_url,
        shared_bytes=settings.shared_cache_bytes,
        input_ttl_s=settings.input_ttl_s,
        scene_cache_bytes=settings.worker_scene_cache_bytes,
        image_cache_bytes=settings.worker_image_cache_bytes,
    )
    app = make_celery(settings.broker_url, settings.render_deadline_s, settings.recycle_after)
    install_worker(app, config)
    install_leases(app, settings.broker_url, settings.task_lease_s)
    name = args.name or f"cubeprobe@{socket.gethostname()}-{os.getpid()}"
    argv = [
        "worker",
        "--pool=prefork",
        f"--concurrency={args.concurrency or default_workers()}",
        f"--queues={','.join(QUEUES)}",
        f"--hostname={name}",
        f"--loglevel={args.log_level.upper()}",
        "--without-gossip",
        "--without-mingle",
    ]
    preload_renderer()
    app.worker_main(argv)
    return 0
