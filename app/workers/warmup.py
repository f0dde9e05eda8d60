"""Scene warm-ups: after POST /scenes one local worker imports the new scene while it has
nothing else to do, so that the first probe of the scene finds it hot (README, "Workers").

A warm-up is what a cold render would do first (renderer.pipeline.warm_scene), minus the
render: it goes into that worker's scene cache, in the room its working set leaves within
the byte budget (SceneCache.warm). It is low priority: the pool keeps at most `PENDING` of
them (the oldest is dropped), and the first slot with no render waiting takes the next one.
One worker per scene is enough: the pool sends the scene's renders to the worker holding it.
"""

from __future__ import annotations

import threading
from collections import deque
from multiprocessing.connection import Connection

from .worker import WarmScene

PENDING = 4  # warm-ups waiting in the pool; a burst of uploads must not queue unbounded work
# Pool stats `warmup_<outcome>`: the worker's answer (imported, hit, too_big, no_room, off;
# "hit" also when a worker is known to hold the scene, so nothing is sent); refused (gone from
# the store, or refused by the importer), failed, timeout, crashed; dropped (pushed out of a
# full queue before it ran).
OUTCOMES = (
    "imported",
    "hit",
    "too_big",
    "no_room",
    "off",
    "refused",
    "failed",
    "timeout",
    "crashed",
    "dropped",
)


class Warmups:
    """Scene ids the pool's workers are to warm, oldest first (any slot thread takes one)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._ids: deque[str] = deque()

    def post(self, scene_id: str) -> bool:
        """Add a scene (once); False when the oldest pending one was dropped to make room."""
        with self._lock:
            if scene_id in self._ids:
                return True
            self._ids.append(scene_id)
            if len(self._ids) > PENDING:
                self._ids.popleft()
                return False
            return True

    def next(self) -> str | None:
        with self._lock:
            return self._ids.popleft() if self._ids else None

    def __bool__(self) -> bool:
        return bool(self._ids)


def exchange(conn: Connection, scene_id: str, deadline_s: float) -> str:
    """Send one warm-up to a worker and wait for its answer within the render deadline; the
    outcome (see OUTCOMES). On "timeout" and "crashed" the caller replaces the worker."""
    try:
        conn.send(WarmScene(scene_id))
        if not conn.poll(deadline_s):
            return "timeout"
        msg = conn.recv()
    except (EOFError, OSError):
        return "crashed"
    if msg[0] == "warmed":
        return str(msg[1])
    return "refused" if msg[0] == "refused" else "failed"
