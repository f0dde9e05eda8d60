"""The result store interface: rendered files by cache key. Every tier implements it."""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from dataclasses import dataclass

# Keys are sha256 hex digests; anything else never reaches a file name.
KEY_RE = re.compile(r"^[0-9a-f]{64}$")


def check_key(key: str) -> str:
    if not KEY_RE.fullmatch(key):
        raise ValueError("a cache key is 64 lowercase hex digits")
    return key


@dataclass(frozen=True)
class StoredResult:
    data: bytes
    media_type: str
    extension: str
    render_ms: float
    encode_ms: float
    filename: str  # for Content-Disposition, e.g. probe-256-cross-horizontal-3f1c2a9be0d4.png


@dataclass
class StoreStats:
    hits: int = 0
    misses: int = 0
    bytes: int = 0
    entries: int = 0
    evictions: int = 0
    errors: int = 0  # I/O failures, served as misses
    corrupt: int = 0  # entries that failed their checksum or length check, deleted


class ResultStore(ABC):
    """get/put never raise for storage trouble: a broken cache degrades to re-rendering."""

    name: str = "store"

    async def open(self) -> None:  # noqa: B027 - optional hook, most tiers need nothing
        """Prepare storage (create directories, index what is there); called at start-up."""

    @abstractmethod
    async def get(self, key: str) -> StoredResult | None: ...

    def peek(self, key: str) -> StoredResult | None:
        """An answer without I/O or awaiting (a memory tier), else None; for the fast path."""
        return None

    @abstractmethod
    async def put(self, key: str, result: StoredResult) -> None: ...

    @abstractmethod
    def stats(self) -> dict[str, StoreStats]:
        """Counters per tier name."""
