"""Result store: rendered files by cache key, memory LRU in front of a disk tier."""

from __future__ import annotations

from pathlib import Path

from .base import KEY_RE, ResultStore, StoredResult, StoreStats, check_key
from .disk import DiskStore
from .memory import MemoryStore
from .tiered import TieredStore


def build_store(data_dir: Path, memory_bytes: int, disk_bytes: int) -> TieredStore:
    """The default two tiers; either bound may be 0 to disable that tier."""
    return TieredStore(MemoryStore(memory_bytes), DiskStore(Path(data_dir) / "cache", disk_bytes))


__all__ = [
    "KEY_RE",
    "DiskStore",
    "MemoryStore",
    "ResultStore",
    "StoreStats",
    "StoredResult",
    "TieredStore",
    "build_store",
    "check_key",
]
