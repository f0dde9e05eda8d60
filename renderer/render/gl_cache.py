"""GL object lifetimes: the objects of one render (`Scope`) and a bounded LRU of reusable
ones (`GLCache`: programs, render targets), released on eviction."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any


class Scope:
    """Releases the GL objects of one render (scene buffers), also when it fails."""

    def __init__(self) -> None:
        self.objects: list[Any] = []

    def add(self, obj: Any) -> Any:
        self.objects.append(obj)
        return obj

    def __enter__(self) -> Scope:
        return self

    def __exit__(self, *exc: object) -> None:
        for obj in reversed(self.objects):
            obj.release()
        self.objects.clear()


class GLCache:
    """A small LRU of GL objects (programs, render targets) released on eviction.

    Render targets are reused between renders of the same size: allocating a 1024 atlas
    costs about as much as drawing it on llvmpipe. Bounded in entries and in bytes; the
    `keep` most recent entries (those one pass is using) are never evicted by `get`."""

    def __init__(self, capacity: int, max_bytes: int = 1 << 62, keep: int = 1) -> None:
        self.capacity, self.max_bytes, self.keep = capacity, max_bytes, keep
        # Not cachetools: two bounds (entries and bytes), `keep` and a GL release per eviction.
        self.items: OrderedDict[Any, tuple[Any, ...]] = OrderedDict()
        self.sizes: dict[Any, int] = {}

    @property
    def nbytes(self) -> int:
        return sum(self.sizes.values())

    def get(self, key: Any, make: Any, nbytes: int = 0) -> tuple[Any, ...]:
        if key in self.items:
            self.items.move_to_end(key)
            return self.items[key]
        value = make()
        self.items[key], self.sizes[key] = value, nbytes
        while len(self.items) > self.keep and (
            len(self.items) > self.capacity or self.nbytes > self.max_bytes
        ):
            self._evict_oldest()
        return value

    def pop(self, key: Any) -> tuple[Any, ...] | None:
        """Take an entry out without releasing it (the caller owns it then)."""
        self.sizes.pop(key, None)
        return self.items.pop(key, None)

    def trim(self) -> None:
        """Between renders: back within the byte bound, however recent the entries."""
        while self.items and self.nbytes > self.max_bytes:
            self._evict_oldest()

    def _evict_oldest(self) -> None:
        key, old = self.items.popitem(last=False)
        del self.sizes[key]
        for obj in reversed(old):
            obj.release()

    def clear(self) -> None:
        while self.items:
            self._evict_oldest()
