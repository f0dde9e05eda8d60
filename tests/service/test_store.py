"""The result store tiers: byte bounds, LRU eviction, atomic writes, checksums, and I/O
failures that degrade to misses."""

from __future__ import annotations

import asyncio
import errno
import os
from collections.abc import Coroutine
from pathlib import Path
from typing import Any

import pytest

from app.store import DiskStore, MemoryStore, StoredResult, TieredStore
from app.store.disk import decode_entry, encode_entry


def result(n: int, fill: int = 1) -> StoredResult:
    return StoredResult(bytes([fill]) * n, "image/png", "png", 1.0, 2.0, f"probe-{n}.png")


def key(i: int) -> str:
    return f"{i:064x}"


def run(coro: Coroutine[Any, Any, None]) -> None:
    asyncio.run(coro)


def test_memory_lru_is_bounded_in_bytes() -> None:
    store = MemoryStore(max_bytes=1000)

    async def go() -> None:
        await store.put(key(1), result(400))
        await store.put(key(2), result(400))
        assert await store.get(key(1)) is not None  # 1 is now most recent
        await store.put(key(3), result(400))  # evicts 2, the least recently used
        assert await store.get(key(2)) is None
        assert await store.get(key(1)) is not None and await store.get(key(3)) is not None
        await store.put(key(4), result(5000))  # larger than the bound: not kept
        assert await store.get(key(4)) is None

    run(go())
    stats = store.stats()["memory"]
    assert stats.bytes == 800 and stats.entries == 2 and stats.evictions == 1


def test_entry_format_detects_every_kind_of_damage() -> None:
    blob = encode_entry(result(300, fill=7))
    assert decode_entry(blob) == result(300, fill=7)
    assert decode_entry(blob[:-1]) is None  # truncated
    assert decode_entry(blob + b"x") is None  # padded
    assert decode_entry(b"") is None
    for i in (0, 10, 50, len(blob) - 1):  # magic, digest, meta, data
        damaged = bytearray(blob)
        damaged[i] ^= 0x01
        assert decode_entry(bytes(damaged)) is None, i


def test_disk_store_round_trip_bound_and_reindex(tmp_path: Path) -> None:
    entry_size = len(encode_entry(result(1000)))
    store = DiskStore(tmp_path, max_bytes=3 * entry_size)
    store.open_sync()
    for i in range(3):
        store.put_sync(key(i), result(1000, fill=i))
    assert store.get_sync(key(0)) == result(1000, fill=0)  # 0 is now most recent
    store.put_sync(key(3), result(1000, fill=3))  # evicts 1
    assert store.get_sync(key(1)) is None
    assert not store.path_for(key(1)).exists()
    stats = store.stats()["disk"]
    assert stats.entries == 3 and stats.bytes == 3 * entry_size and stats.evictions == 1

    # A new process finds the entries and the bound again.
    again = DiskStore(tmp_path, max_bytes=2 * entry_size)
    again.open_sync()
    assert again.stats()["disk"].entries == 2
    assert again.get_sync(key(3)) == result(1000, fill=3)


def test_stray_files_in_the_cache_are_not_indexed(tmp_path: Path) -> None:
    entry_size = len(encode_entry(result(10)))
    store = DiskStore(tmp_path, max_bytes=entry_size)
    store.open_sync()
    store.put_sync(key(1), result(10))
    objects = tmp_path / "objects"
    (objects / "zz").mkdir()
    (objects / "zz" / ("Z" * 64)).write_bytes(b"x" * 10_000)  # 64 characters, not a key
    (objects / "ab").mkdir()
    (objects / "ab" / key(2)).write_bytes(b"y" * 10_000)  # a key, in the wrong folder
    again = DiskStore(tmp_path, max_bytes=entry_size)
    again.open_sync()  # must neither crash nor count them
    assert again.stats()["disk"].entries == 1 and again.stats()["disk"].bytes == entry_size
    assert again.get_sync(key(1)) == result(10)


def test_disk_writes_are_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    store = DiskStore(tmp_path, max_bytes=1 << 20)
    store.open_sync()
    store.put_sync(key(1), result(100, fill=1))

    def crash(src: str, dst: str) -> None:
        raise OSError(errno.EIO, "simulated crash before the rename")

    monkeypatch.setattr(os, "replace", crash)
    store.put_sync(key(1), result(100, fill=2))  # fails: the old entry must stay whole
    store.put_sync(key(2), result(100, fill=2))  # fails: no partial file may appear
    monkeypatch.undo()
    assert store.get_sync(key(1)) == result(100, fill=1)
    assert store.get_sync(key(2)) is None
    assert not store.path_for(key(2)).exists()
    assert list((tmp_path / "tmp").iterdir()) == []  # temporaries cleaned up
    assert store.stats()["disk"].errors == 2
    # Stale temporaries from a killed process are swept at start-up.
    (tmp_path / "tmp" / "leftover").write_bytes(b"partial")
    DiskStore(tmp_path, max_bytes=1 << 20).open_sync()
    assert list((tmp_path / "tmp").iterdir()) == []


def test_a_corrupt_read_does_not_delete_an_entry_written_meanwhile(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import app.store.disk as disk

    entry_size = len(encode_entry(result(100)))
    store = DiskStore(tmp_path, max_bytes=1 << 20)
    store.open_sync()
    store.put_sync(key(1), result(100, fill=1))
    store.path_for(key(1)).write_bytes(b"torn")  # damaged on disk

    def decode_while_another_thread_writes(blob: bytes) -> StoredResult | None:
        # Between this reader's read and its check, another request re-renders the key.
        store.put_sync(key(1), result(100, fill=2))
        return decode_entry(blob)

    monkeypatch.setattr(disk, "decode_entry", decode_while_another_thread_writes)
    assert store.get_sync(key(1)) is None  # what this reader read was corrupt
    monkeypatch.undo()
    assert store.get_sync(key(1)) == result(100, fill=2)  # the new entry survived
    stats = store.stats()["disk"]
    assert stats.corrupt == 1 and stats.entries == 1 and stats.bytes == entry_size


def test_a_read_that_races_an_eviction_does_not_index_the_deleted_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import app.store.disk as disk

    entry_size = len(encode_entry(result(100)))
    store = DiskStore(tmp_path, max_bytes=2 * entry_size)
    store.open_sync()
    store.put_sync(key(1), result(100, fill=1))
    store.put_sync(key(2), result(100, fill=2))

    def decode_while_others_evict(blob: bytes) -> StoredResult | None:
        monkeypatch.setattr(disk, "decode_entry", decode_entry)
        store.put_sync(key(3), result(100, fill=3))  # evicts 1
        store.put_sync(key(4), result(100, fill=4))  # evicts 2, the key being read
        return decode_entry(blob)

    monkeypatch.setattr(disk, "decode_entry", decode_while_others_evict)
    assert store.get_sync(key(2)) == result(100, fill=2)  # what was read is still good
    on_disk = sum(p.stat().st_size for p in (tmp_path / "objects").rglob("*") if p.is_file())
    stats = store.stats()["disk"]
    assert not store.path_for(key(2)).exists()
    assert stats.entries == 2 and stats.bytes == on_disk == 2 * entry_size


def test_a_missing_file_keeps_the_index_of_an_entry_written_meanwhile(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    entry_size = len(encode_entry(result(100)))
    store = DiskStore(tmp_path, max_bytes=1 << 20)
    store.open_sync()
    real_open = open

    def open_then_lose_the_race(path: Any, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
        if mode == "rb" and Path(path) == store.path_for(key(1)):
            monkeypatch.setattr("builtins.open", real_open)
            store.put_sync(key(1), result(100, fill=3))  # lands after the failed open
            raise FileNotFoundError(errno.ENOENT, "not yet there", str(path))
        return real_open(path, mode, *args, **kwargs)

    monkeypatch.setattr("builtins.open", open_then_lose_the_race)
    assert store.get_sync(key(1)) is None
    monkeypatch.undo()
    stats = store.stats()["disk"]
    assert stats.entries == 1 and stats.bytes == entry_size  # the bound still counts it
    assert store.get_sync(key(1)) == result(100, fill=3)


def test_disk_full_degrades_to_misses(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    store = DiskStore(tmp_path, max_bytes=1 << 20)
    store.open_sync()
    real_open = open

    def full_disk(path: Any, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
        if "w" in mode:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_open(path, mode, *args, **kwargs)

    monkeypatch.setattr("builtins.open", full_disk)
    store.put_sync(key(5), result(10))  # no exception
    monkeypatch.undo()
    assert store.get_sync(key(5)) is None
    assert store.stats()["disk"].errors == 1


def test_unusable_directory_is_a_miss_not_an_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    store = DiskStore(blocker / "cache", max_bytes=1 << 20)
    store.open_sync()  # logs, does not raise
    store.put_sync(key(1), result(10))
    assert store.get_sync(key(1)) is None
    assert store.stats()["disk"].errors >= 2


def test_keys_are_checked_before_they_become_paths(tmp_path: Path) -> None:
    store = DiskStore(tmp_path, max_bytes=1 << 20)
    for bad in ["../../etc/passwd", "A" * 64, "0" * 63, key(1) + "/x"]:
        with pytest.raises(ValueError):
            store.path_for(bad)


def test_tiered_promotes_disk_hits_to_memory(tmp_path: Path) -> None:
    memory, disk = MemoryStore(1 << 20), DiskStore(tmp_path, 1 << 20)
    tiered = TieredStore(memory, disk)

    async def go() -> None:
        await tiered.open()
        await disk.put(key(9), result(50))
        assert memory.get_now(key(9)) is None
        assert await tiered.get(key(9)) == result(50)
        assert memory.get_now(key(9)) == result(50)

    run(go())
    assert set(tiered.stats()) == {"memory", "disk"}
