"""A ZIP written member by member and handed out as it grows (stdlib zipfile, no copy of the
whole archive anywhere).

zipfile writes a member's local header, its data, then seeks back to fill in the CRC and
sizes. `_Window` lets it seek only within bytes not yet handed out, which is exactly that
one member, so every local header carries its real CRC and sizes (no data descriptors:
streaming readers such as Java's ZipInputStream refuse those on stored entries). Members
are ZIP_STORED (PNG and KTX2 are compressed already) with a fixed time stamp, so the same
members give the same bytes; Zip64 records are added where sizes need them.

Hand-written over stdlib zipfile: the streaming-ZIP packages put a streamed member's CRC
and sizes in a data descriptor, which those readers refuse.
"""

from __future__ import annotations

import zipfile
from collections.abc import Iterator
from typing import IO, cast

_EPOCH = (1980, 1, 1, 0, 0, 0)
_MODE = 0o644 << 16  # -rw-r--r--
CHUNK = 1 << 20


class _Window:
    """A write-only file whose bytes before `taken` are gone (sent to the client)."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._taken = 0  # absolute offset of _buf[0]
        self._pos = 0

    def tell(self) -> int:
        return self._pos

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = 0) -> int:
        end = self._taken + len(self._buf)
        target = {0: offset, 1: self._pos + offset, 2: end + offset}[whence]
        if not self._taken <= target <= end:
            raise OSError("cannot seek into bytes already sent")
        self._pos = target
        return target

    def write(self, data: bytes | bytearray | memoryview) -> int:
        start = self._pos - self._taken
        self._buf[start : start + len(data)] = data
        self._pos += len(data)
        return len(data)

    def flush(self) -> None:
        pass

    def take(self) -> bytes:
        data = bytes(self._buf)
        self._taken += len(self._buf)
        self._buf.clear()
        return data


class ZipStream:
    """`add` a member, get its bytes; `finish` for the central directory."""

    def __init__(self) -> None:
        self._out = _Window()
        # ZipFile only needs write/tell/flush/seekable of its file, which _Window provides.
        self._zip = zipfile.ZipFile(
            cast(IO[bytes], self._out), "w", zipfile.ZIP_STORED, allowZip64=True
        )

    def add(self, name: str, data: bytes) -> Iterator[bytes]:
        info = zipfile.ZipInfo(name, date_time=_EPOCH)
        info.compress_type = zipfile.ZIP_STORED
        info.external_attr = _MODE
        info.create_system = 3  # unix, whatever platform writes it
        self._zip.writestr(info, data)
        return _chunks(self._out.take())

    def finish(self) -> Iterator[bytes]:
        self._zip.close()
        return _chunks(self._out.take())


def _chunks(data: bytes) -> Iterator[bytes]:
    view = memoryview(data)
    for start in range(0, len(view), CHUNK):
        yield bytes(view[start : start + CHUNK])
