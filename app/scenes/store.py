"""SceneStore: uploaded glTF files, content-addressed under `<data_dir>/scenes/`.

Layout: `objects/<id[:2]>/<id>` holds the bytes as uploaded, `<id>.json` beside it the
summary POST /scenes answered (with the media type), `tmp/` the uploads in progress. Bounded
in bytes (file + summary) with least-recently-used eviction; a pinned id (a scene an
unfinished batch uses) is never evicted. Hand-written like app/store/disk.py: the files must
be plain and servable by path, and pins are ours.

The bytes need no checksum of their own: the id is their SHA-256, and `read` can verify it.
"""

from __future__ import annotations

import json
import logging
import os
import re
import threading
import uuid
from collections import Counter, OrderedDict
from pathlib import Path
from typing import Any

from renderer.request import SCENE_ID_PATTERN

log = logging.getLogger("cubeprobe.scenes")

MEDIA_TYPES = ("model/gltf-binary", "model/gltf+json")


class SceneStore:
    def __init__(self, root: Path, max_bytes: int) -> None:
        self.root = Path(root)
        self.max_bytes = max_bytes
        # id -> bytes on disk, LRU first; not cachetools: eviction skips pinned scenes
        self._index: OrderedDict[str, int] = OrderedDict()
        self._pins: Counter[str] = Counter()
        self._lock = threading.Lock()
        self.evictions = 0

    # -- paths ---------------------------------------------------------------------------
    @staticmethod
    def check_id(scene_id: str) -> str:
        if not re.fullmatch(SCENE_ID_PATTERN, scene_id):
            raise ValueError("a scene id is 64 lowercase hex digits")
        return scene_id

    def file_path(self, scene_id: str) -> Path:
        self.check_id(scene_id)
        return self.root / "objects" / scene_id[:2] / scene_id

    def info_path(self, scene_id: str) -> Path:
        return self.file_path(scene_id).with_suffix(".json")

    def tmp_path(self) -> Path:
        return self.root / "tmp" / uuid.uuid4().hex

    # -- life cycle ----------------------------------------------------------------------
    def open_sync(self) -> None:
        """Create the folders, drop uploads a crash left behind, index what is stored."""
        (self.root / "objects").mkdir(parents=True, exist_ok=True)
        tmp = self.root / "tmp"
        tmp.mkdir(exist_ok=True)
        for stale in tmp.iterdir():
            stale.unlink(missing_ok=True)
        found = []
        for sub in (self.root / "objects").iterdir():
            if not sub.is_dir():
                continue
            for entry in os.scandir(sub):
                name = entry.name
                if entry.is_file() and len(name) == 64 and name[:2] == sub.name:
                    info = Path(entry.path).with_suffix(".json")
                    if not info.exists():  # torn store (crash between the two renames)
                        Path(entry.path).unlink(missing_ok=True)
                        continue
                    st = entry.stat()
                    found.append((st.st_atime, name, st.st_size + info.stat().st_size))
        with self._lock:
            self._index.clear()
            for _, scene_id, size in sorted(found):  # oldest first
                self._index[scene_id] = size

    # -- reading -------------------------------------------------------------------------
    def has(self, scene_id: str) -> bool:
        with self._lock:
            return scene_id in self._index

    def info(self, scene_id: str) -> dict[str, Any] | None:
        """The stored summary, or None when the scene is not here."""
        try:
            data: dict[str, Any] = json.loads(self.info_path(scene_id).read_text())
        except (OSError, ValueError):
            return None
        self.touch(scene_id)
        return data

    def read(self, scene_id: str) -> bytes:
        """The file's bytes; KeyError when it is not stored (the SceneSource contract)."""
        try:
            data = self.file_path(scene_id).read_bytes()
        except (OSError, ValueError):
            raise KeyError(scene_id) from None
        self.touch(scene_id)
        return data

    def touch(self, scene_id: str) -> None:
        with self._lock:
            if scene_id in self._index:
                self._index.move_to_end(scene_id)

    # -- writing -------------------------------------------------------------------------
    def put(self, scene_id: str, tmp_file: Path, info: dict[str, Any]) -> bool:
        """Move a validated upload into place; False when it was already stored (then the
        temporary file is removed and the stored one kept)."""
        target = self.file_path(scene_id)
        info_text = json.dumps(info, sort_keys=True).encode()
        with self._lock:
            if scene_id in self._index and target.exists():
                self._index.move_to_end(scene_id)
                tmp_file.unlink(missing_ok=True)
                return False
            target.parent.mkdir(parents=True, exist_ok=True)
            info_tmp = self.tmp_path()
            info_tmp.write_bytes(info_text)
            # The bytes first, then the summary: open_sync treats bytes without a summary
            # as torn and deletes them.
            os.replace(tmp_file, target)
            os.replace(info_tmp, self.info_path(scene_id))
            self._index[scene_id] = target.stat().st_size + len(info_text)
            self._evict_over_bound(keep=scene_id)
            return True

    def delete(self, scene_id: str) -> bool:
        with self._lock:
            known = self._index.pop(scene_id, None) is not None
            self._unlink(scene_id)
            return known

    # -- pins (unfinished batches) -------------------------------------------------------
    def pin(self, scene_id: str) -> None:
        with self._lock:
            self._pins[scene_id] += 1

    def unpin(self, scene_id: str) -> None:
        with self._lock:
            self._pins[scene_id] -= 1
            if self._pins[scene_id] <= 0:
                del self._pins[scene_id]

    def pinned(self, scene_id: str) -> bool:
        with self._lock:
            return self._pins[scene_id] > 0

    # -- bookkeeping ---------------------------------------------------------------------
    @property
    def bytes(self) -> int:
        with self._lock:
            return sum(self._index.values())

    def __len__(self) -> int:
        with self._lock:
            return len(self._index)

    def _unlink(self, scene_id: str) -> None:
        for path in (self.file_path(scene_id), self.info_path(scene_id)):
            try:
                path.unlink(missing_ok=True)
            except OSError as exc:
                log.warning("cannot delete scene file %s: %s", path.name, exc)

    def _evict_over_bound(self, keep: str) -> None:
        """Oldest unpinned first; the file just stored stays even when alone over bound."""
        total = sum(self._index.values())
        for scene_id in list(self._index):
            if total <= self.max_bytes:
                break
            if scene_id == keep or self._pins[scene_id] > 0:
                continue
            total -= self._index.pop(scene_id)
            self._unlink(scene_id)
            self.evictions += 1
            log.info("evicted scene %s (store over %d bytes)", scene_id[:16], self.max_bytes)
