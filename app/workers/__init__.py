"""Render workers: the Executor interface (base.py) and its local process pool (pool.py)."""

from .base import (
    BrokerUnavailable,
    Executor,
    ExecutorError,
    ExecutorStatus,
    Priority,
    QueueFull,
    RendererUnavailable,
    RenderFailed,
    RenderOutput,
    RenderTimeout,
    SceneRefused,
    WorkerCrashed,
    WorkerInfo,
)
from .pool import ProcessPool

__all__ = [
    "BrokerUnavailable",
    "Executor",
    "ExecutorError",
    "ExecutorStatus",
    "Priority",
    "ProcessPool",
    "QueueFull",
    "RenderFailed",
    "RenderOutput",
    "RenderTimeout",
    "RendererUnavailable",
    "SceneRefused",
    "WorkerCrashed",
    "WorkerInfo",
]
