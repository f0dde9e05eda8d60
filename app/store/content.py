"""ContentStore: uploaded files (glTF scenes under `<data_dir>/scenes/`, images under
`<data_dir>/images/`), content-addressed by the SHA-256 of their bytes.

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

from . import layout

log = logging.getLogger("cubeprobe.uploads")


class ContentStore:
    def __init__(self, root: Path, max_bytes: int) -> None:
        self.root = Path(root)
        self.max_bytes = max_bytes
        # id -> bytes on disk, LRU first; not cachetools: eviction skips pinned ids
        self._index: OrderedDict[str, int] = OrderedDict()
        self._pins: Counter[str] = Counter()
        self._lock = threading.Lock()
        self.evictions = 0

    # -- paths ---------------------------------------------------------------------------
    @staticmethod
    def check_id(item_id: str) -> str:
        if not re.fullmatch(SCENE_ID_PATTERN, item_id):
            raise ValueError("an id is 64 lowercase hex digits")
        return item_id

    def file_path(self, item_id: str) -> Path:
        self.check_id(item_id)
        return self.root / "objects" / item_id[:2] / item_id

    def info_path(self, item_id: str) -> Path:
        return self.file_path(item_id).with_suffix(".json")

    def tmp_path(self) -> Path:
        return self.root / "tmp" / uuid.uuid4().hex

    # -- life cycle ----------------------------------------------------------------------
    def open_sync(self) -> None:
        """Create the folders, drop uploads a crash left behind, index what is stored."""
        layout.prepare(self.root)
        found = []
        for entry in layout.stored(self.root):
            info = Path(entry.path).with_suffix(".json")
            if not info.exists():  # torn store (crash between the two renames)
                Path(entry.path).unlink(missing_ok=True)
                continue
            st = entry.stat()
            found.append((st.st_atime, entry.name, st.st_size + info.stat().st_size))
        with self._lock:
            self._index.clear()
            for _, item_id, size in sorted(found):  # oldest first
                self._index[item_id] = size

    # -- reading -------------------------------------------------------------------------
    def has(self, item_id: str) -> bool:
        with self._lock:
            return item_id in self._index

    def info(self, item_id: str) -> dict[str, Any] | None:
        """The stored summary, or None when the file is not here."""
        try:
            data: dict[str, Any] = json.loads(self.info_path(item_id).read_text())
        except (OSError, ValueError):
            return None
        self.touch(item_id)
        return data

    def read(self, item_id: str) -> bytes:
        """The file's bytes; KeyError when it is not stored (the SceneSource contract)."""
        try:
            data = self.file_path(item_id).read_bytes()
        except (OSError, ValueError):
            raise KeyError(item_id) from None
        self.touch(item_id)
        return data

    def touch(self, item_id: str) -> None:
        with self._lock:
            if item_id in self._index:
                self._index.move_to_end(item_id)

    # -- writing -------------------------------------------------------------------------
    def put(self, item_id: str, tmp_file: Path, info: dict[str, Any]) -> bool:
        """Move a validated upload into place; False when it was already stored (then the
        temporary file is removed and the stored one kept)."""
        target = self.file_path(item_id)
        info_text = json.dumps(info, sort_keys=True).encode()
        with self._lock:
            if item_id in self._index and target.exists():
                self._index.move_to_end(item_id)
                tmp_file.unlink(missing_ok=True)
                return False
            target.parent.mkdir(parents=True, exist_ok=True)
            info_tmp = self.tmp_path()
            info_tmp.write_bytes(info_text)
            # The bytes first, then the summary: open_sync treats bytes without a summary
            # as torn and deletes them.
            os.replace(tmp_file, target)
            os.replace(info_tmp, self.info_path(item_id))
            self._index[item_id] = target.stat().st_size + len(info_text)
            self._evict_over_bound(keep=item_id)
            return True

    def delete(self, item_id: str) -> bool:
        with self._lock:
            known = self._index.pop(item_id, None) is not None
            self._unlink(item_id)
            return known

    # -- pins (unfinished batches) -------------------------------------------------------
    def pin(self, item_id: str) -> None:
        with self._lock:
            self._pins[item_id] += 1

    def unpin(self, item_id: str) -> None:
        with self._lock:
            self._pins[item_id] -= 1
            if self._pins[item_id] <= 0:
                del self._pins[item_id]

    def pinned(self, item_id: str) -> bool:
        with self._lock:
            return self._pins[item_id] > 0

    # -- bookkeeping ---------------------------------------------------------------------
    @property
    def bytes(self) -> int:
        with self._lock:
            return sum(self._index.values())

    def __len__(self) -> int:
        with self._lock:
            return len(self._index)

    def _unlink(self, item_id: str) -> None:
        for path in (self.file_path(item_id), self.info_path(item_id)):
            try:
                path.unlink(missing_ok=True)
            except OSError as exc:
                log.warning("cannot delete stored file %s: %s", path.name, exc)

    def _evict_over_bound(self, keep: str) -> None:
        """Oldest unpinned first; the file just stored stays even when alone over bound."""
        total = sum(self._index.values())
        for item_id in list(self._index):
            if total <= self.max_bytes:
                break
            if item_id == keep or self._pins[item_id] > 0:
                continue
            total -= self._index.pop(item_id)
            self._unlink(item_id)
            self.evictions += 1
            log.info("evicted %s (store over %d bytes)", item_id[:16], self.max_bytes)
