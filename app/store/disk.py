"""Disk tier: one file per key, bounded in bytes with least-recently-used eviction.

Written here rather than with diskcache because every entry must carry a checksum that is
verified on each read (diskcache stores values as-is), and because plain files named by key
are easy to inspect, back up and serve. Entry format:

    magic (8) | sha256 of meta+data (32) | data length (8) | meta length (4) | meta JSON | data

Writes go to tmp/ and are renamed into place (os.replace is atomic), so a reader sees a
whole old entry, a whole new one, or none. There is no fsync: an entry torn by a power cut
fails its checksum, is deleted and re-rendered, which is cheaper than syncing every write.
Any OSError (disk full, unreadable or missing directory) counts as an error and a miss.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import logging
import os
import struct
import threading
import uuid
from collections import OrderedDict
from pathlib import Path

from . import layout
from .base import ResultStore, StoredResult, StoreStats, check_key

log = logging.getLogger("cubeprobe.store")

MAGIC = b"CUBEPRB1"
_HEADER = struct.Struct("<8s32sQI")


def encode_entry(result: StoredResult) -> bytes:
    meta = json.dumps(
        {
            "media_type": result.media_type,
            "extension": result.extension,
            "render_ms": result.render_ms,
            "encode_ms": result.encode_ms,
            "filename": result.filename,
        }
    ).encode()
    digest = hashlib.sha256(meta + result.data).digest()
    return _HEADER.pack(MAGIC, digest, len(result.data), len(meta)) + meta + result.data


def decode_entry(blob: bytes) -> StoredResult | None:
    """The entry, or None when it is truncated, padded or fails its checksum."""
    if len(blob) < _HEADER.size:
        return None
    magic, digest, data_len, meta_len = _HEADER.unpack_from(blob)
    body = memoryview(blob)[_HEADER.size :]
    if magic != MAGIC or len(body) != meta_len + data_len:
        return None
    if hashlib.sha256(body).digest() != digest:
        return None
    try:
        meta = json.loads(bytes(body[:meta_len]))
        return StoredResult(
            data=bytes(body[meta_len:]),
            media_type=str(meta["media_type"]),
            extension=str(meta["extension"]),
            render_ms=float(meta["render_ms"]),
            encode_ms=float(meta["encode_ms"]),
            filename=str(meta["filename"]),
        )
    except (ValueError, KeyError, TypeError):
        return None


def _identity(st: os.stat_result) -> tuple[int, ...]:
    """Which file this is: an inode number alone can be reused by the next write."""
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


class DiskStore(ResultStore):
    name = "disk"

    def __init__(self, root: Path, max_bytes: int) -> None:
        self.root = Path(root)
        self.max_bytes = max_bytes
        # key -> file size, LRU first; not cachetools: each eviction unlinks a file and logs
        # its error, which an LRUCache would do hidden inside __setitem__
        self._index: OrderedDict[str, int] = OrderedDict()
        self._stats = StoreStats()
        self._lock = threading.Lock()

    # -- paths ---------------------------------------------------------------------------
    def path_for(self, key: str) -> Path:
        check_key(key)
        return self.root / "objects" / key[:2] / key

    async def open(self) -> None:
        await asyncio.to_thread(self.open_sync)

    def open_sync(self) -> None:
        """Create the directories, drop stale temporaries and index the entries present."""
        if self.max_bytes <= 0:
            return
        try:
            layout.prepare(self.root)
            found = []
            for entry in layout.stored(self.root):
                st = entry.stat()
                found.append((st.st_mtime, entry.name, st.st_size))
        except OSError as exc:
            self._error("open", exc)
            return
        with self._lock:
            for _, key, size in sorted(found):  # oldest first: the LRU order we can recover
                self._index[key] = size
            self._stats.bytes = sum(self._index.values())
            self._stats.entries = len(self._index)
            self._evict_over_bound()

    def _error(self, op: str, exc: OSError) -> None:
        self._stats.errors += 1
        # Log the first few, then every 100th: a full disk would otherwise flood the log.
        if self._stats.errors <= 5 or self._stats.errors % 100 == 0:
            log.warning(
                "disk cache %s failed (%s), rendering instead: %s",
                op,
                type(exc).__name__,
                exc.strerror or exc,
            )

    # -- ResultStore -----------------------------------------------------------------------
    async def get(self, key: str) -> StoredResult | None:
        return await asyncio.to_thread(self.get_sync, key)

    async def put(self, key: str, result: StoredResult) -> None:
        await asyncio.to_thread(self.put_sync, key, result)

    def get_sync(self, key: str) -> StoredResult | None:
        if self.max_bytes <= 0:
            return None
        path = self.path_for(key)
        try:
            with open(path, "rb") as fh:
                identity = _identity(os.fstat(fh.fileno()))
                blob = fh.read()
        except FileNotFoundError:
            with self._lock:
                if not self._exists(path):  # else a put landed since: keep its index entry
                    self._forget(key)
                self._stats.misses += 1
            return None
        except OSError as exc:
            with self._lock:
                self._error("read", exc)
                self._stats.misses += 1
            return None
        result = decode_entry(blob)
        with self._lock:
            if result is None:
                self._stats.corrupt += 1
                self._stats.misses += 1
                # Delete only the file we read: a put may have replaced it meanwhile (puts
                # rename under this lock, so the check and the unlink cannot be overtaken).
                if self._identity_of(path) == identity:
                    self._forget(key)
                    self._unlink(path, "delete")
                    log.warning("disk cache entry %s is corrupt; deleted, will re-render", key)
                return None
            self._stats.hits += 1
            if key not in self._index:
                # Written by an earlier run or another process, or evicted since we read it:
                # index it only if the file we read is still there.
                if self._identity_of(path) != identity:
                    return result
                self._index[key] = len(blob)
                self._stats.bytes += len(blob)
                self._stats.entries = len(self._index)
            self._index.move_to_end(key)
            return result

    def put_sync(self, key: str, result: StoredResult) -> None:
        if self.max_bytes <= 0:
            return
        blob = encode_entry(result)
        if len(blob) > self.max_bytes:
            return
        path = self.path_for(key)
        tmp = self.root / "tmp" / f"{key}.{uuid.uuid4().hex}"
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp.parent.mkdir(parents=True, exist_ok=True)
            with open(tmp, "wb") as fh:
                fh.write(blob)
            # The rename and the index change are one step under the lock, so eviction and
            # the corrupt-entry check always see a file and an index that agree.
            with self._lock:
                os.replace(tmp, path)
                self._forget(key)
                self._index[key] = len(blob)
                self._stats.bytes += len(blob)
                self._stats.entries = len(self._index)
                self._evict_over_bound()
        except OSError as exc:
            with self._lock:
                self._error("write", exc)
            try:
                tmp.unlink(missing_ok=True)
            except OSError:
                pass

    def stats(self) -> dict[str, StoreStats]:
        with self._lock:
            return {self.name: StoreStats(**vars(self._stats))}

    # -- bookkeeping (caller holds the lock) -------------------------------------------
    @staticmethod
    def _identity_of(path: Path) -> tuple[int, ...] | None:
        try:
            return _identity(path.stat())
        except OSError:
            return None

    def _exists(self, path: Path) -> bool:
        return self._identity_of(path) is not None

    def _unlink(self, path: Path, op: str) -> None:
        try:
            path.unlink(missing_ok=True)
        except OSError as exc:
            self._error(op, exc)

    def _forget(self, key: str) -> None:
        size = self._index.pop(key, None)
        if size is not None:
            self._stats.bytes -= size
            self._stats.entries = len(self._index)

    def _evict_over_bound(self) -> None:
        while self._stats.bytes > self.max_bytes and self._index:
            key, size = self._index.popitem(last=False)
            self._stats.bytes -= size
            self._stats.evictions += 1
            self._unlink(self.path_for(key), "evict")
        self._stats.entries = len(self._index)
