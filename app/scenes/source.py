"""The SceneSource the render workers get: reads stored scene files by id, from disk.

Picklable (a path only), so it crosses into a spawned worker process; the renderer's own
LRU keeps what it imported, so a worker reads a file once per scene it renders."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from renderer.request import SCENE_ID_PATTERN


@dataclass(frozen=True)
class StoreSceneSource:
    root: Path  # <data_dir>/scenes, as ContentStore (app/store/content.py) lays it out

    def read(self, scene_id: str) -> bytes:
        import re

        if not re.fullmatch(SCENE_ID_PATTERN, scene_id):
            raise KeyError(scene_id)
        try:
            return (self.root / "objects" / scene_id[:2] / scene_id).read_bytes()
        except OSError:
            raise KeyError(scene_id) from None
