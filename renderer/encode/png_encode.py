"""Fast, deterministic PNG writer for 8-bit RGBA images.

Written by hand rather than with Pillow because Pillow deflates on one thread only and
cannot take rows we filtered ourselves; here filtering and deflate run in a thread pool
(numpy, isal and zlib all release the GIL on large buffers).

How the stream is built: the scanlines are cut into pieces of whole rows whose boundaries
depend only on the image shape. Each piece is filtered and compressed on its own as raw
deflate, ending with a full flush (byte-aligned, not final) except the last piece, which is
finished. Concatenated, the pieces form one valid deflate stream; wrapped in a zlib header
and the adler32 of all filtered bytes (combined from per-piece checksums) it is the IDAT
payload. Every piece depends only on its own rows, so the output bytes do not depend on
thread timing or on the number of worker threads.

Choices, measured on a rendered sky/ground/spheres cross (`python -m bench.png_bench`):
filter Sub on every row beats None, Up, Average and Paeth in size with isal and costs one
vectorised subtraction; per-row adaptive selection (minimum sum of absolute values over
None/Sub/Up/Paeth) saved under 3 % at several times the filtering cost, so it is not used.
isal level 2 (its default) matches level 1 in speed and is slightly smaller on noisy
content; level 3 is slower and often larger; zlib at any level is 4-10x slower.
"""

from __future__ import annotations

import os
import struct
import threading
import zlib
from concurrent.futures import ThreadPoolExecutor
from types import ModuleType
from typing import Literal

import numpy as np

_isal: ModuleType | None
try:  # python-isal: SIMD deflate and checksums, raw streams with flush modes supported.
    from isal import isal_zlib as _isal
except ImportError:  # pragma: no cover - isal is a declared dependency
    _isal = None

FilterName = Literal["none", "sub", "up"]
Backend = Literal["isal", "zlib"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DEFAULT_BACKEND: Backend = "isal" if _isal is not None else "zlib"
DEFAULT_LEVEL = 2 if _isal is not None else 1
DEFAULT_FILTER: FilterName = "sub"
# Filtered bytes per piece. Small enough to balance the load across threads when content
# varies (empty cells compress far faster than sky), large enough that the lost history at
# each restart and the 5-byte flush marker cost well under 1 %.
PIECE_BYTES = 1 << 20
# Bytes per IDAT chunk; a chunk length must stay below 2**31.
IDAT_MAX = 1 << 28
_FILTER_CODE: dict[str, int] = {"none": 0, "sub": 1, "up": 2}
_ADLER_BASE = 65521

_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def _executor() -> ThreadPoolExecutor:
    # One shared pool: creating threads per call would cost more than small images take.
    global _pool
    with _pool_lock:
        if _pool is None:
            # CPUs this process may run on (cgroup/affinity aware where the OS says so).
            cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
            workers = max(1, min(8, cpus or os.cpu_count() or 1))
            _pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="png-deflate")
        return _pool


def adler32_combine(adler1: int, adler2: int, len2: int) -> int:
    """adler32(a + b) from adler32(a), adler32(b) and len(b) (zlib's adler32_combine)."""
    rem = len2 % _ADLER_BASE
    sum1 = adler1 & 0xFFFF
    sum2 = (rem * sum1) % _ADLER_BASE
    sum1 = (sum1 + (adler2 & 0xFFFF) + _ADLER_BASE - 1) % _ADLER_BASE
    sum2 = (sum2 + (adler1 >> 16) + (adler2 >> 16) + _ADLER_BASE - rem) % _ADLER_BASE
    return sum1 | (sum2 << 16)


def _chunk(kind: bytes, data: bytes | memoryview) -> bytes:
    crc32 = _isal.crc32 if _isal is not None else zlib.crc32  # same values; isal is SIMD
    crc = crc32(data, crc32(kind))
    return b"".join((struct.pack(">I", len(data)), kind, data, struct.pack(">I", crc)))


def filter_rows(rows: np.ndarray, prev: np.ndarray | None, filt: FilterName) -> np.ndarray:
    """Filtered scanlines (filter byte + data) of `rows`, shape (n, stride) uint8.

    `prev` is the raw row above the first one (None at the top of the image); only Up uses it.
    uint8 arithmetic wraps modulo 256, exactly as PNG filters are defined.
    """
    n, stride = rows.shape
    out = np.empty((n, stride + 1), dtype=np.uint8)
    out[:, 0] = _FILTER_CODE[filt]
    data = out[:, 1:]
    if filt == "none":
        data[:] = rows
    elif filt == "sub":
        data[:, :4] = rows[:, :4]
        np.subtract(rows[:, 4:], rows[:, :-4], out=data[:, 4:])
    elif filt == "up":
        if prev is None:
            data[0] = rows[0]
        else:
            np.subtract(rows[0], prev, out=data[0])
        np.subtract(rows[1:], rows[:-1], out=data[1:])
    else:
        raise ValueError(f"unknown filter {filt!r}")
    return out


def _deflate_lib(backend: Backend) -> ModuleType:
    # isal_zlib mirrors zlib's interface, so either module serves below.
    if backend == "isal":
        if _isal is None:
            raise RuntimeError("python-isal is not installed")
        return _isal
    if backend == "zlib":
        return zlib
    raise ValueError(f"unknown backend {backend!r}")


def _encode_piece(
    raw: np.ndarray, y0: int, y1: int, last: bool, filt: FilterName, backend: Backend, level: int
) -> tuple[bytes, int, int]:
    filtered = filter_rows(raw[y0:y1], raw[y0 - 1] if y0 > 0 else None, filt)
    lib = _deflate_lib(backend)
    comp = lib.compressobj(level, lib.DEFLATED, -15)  # negative wbits: raw deflate, no header
    body = comp.compress(filtered.data) + comp.flush(lib.Z_FINISH if last else lib.Z_FULL_FLUSH)
    data = filtered.data  # a zero-copy buffer
    checksum = _isal.adler32(data) if _isal is not None else zlib.adler32(data)
    return body, checksum, filtered.nbytes


def encode_png(
    image: np.ndarray,
    *,
    level: int = DEFAULT_LEVEL,
    filt: FilterName = DEFAULT_FILTER,
    backend: Backend = DEFAULT_BACKEND,
) -> bytes:
    """PNG bytes (8-bit RGBA, colour type 6, no interlace) of an (H, W, 4) uint8 image.

    The keyword arguments exist for benchmarks and tests; the defaults are the measured choice.
    """
    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 4:
        raise ValueError(f"expected an (H, W, 4) uint8 array, got {img.shape} {img.dtype}")
    h, w = img.shape[:2]
    if h < 1 or w < 1 or h >= 2**31 or w >= 2**31:
        raise ValueError(f"PNG dimensions must be 1..2**31-1, got {w}x{h}")
    raw = np.ascontiguousarray(img).reshape(h, w * 4)
    rows_per_piece = max(1, PIECE_BYTES // (w * 4 + 1))
    bounds = [(y, min(h, y + rows_per_piece)) for y in range(0, h, rows_per_piece)]
    jobs = [(y0, y1, i == len(bounds) - 1) for i, (y0, y1) in enumerate(bounds)]
    if len(jobs) == 1:  # small image: thread hand-off would cost more than it saves
        results = [_encode_piece(raw, *jobs[0], filt, backend, level)]
    else:
        pool = _executor()
        futures = [pool.submit(_encode_piece, raw, *job, filt, backend, level) for job in jobs]
        results = [f.result() for f in futures]  # in piece order: deterministic bytes

    adler = 1
    for _, checksum, length in results:
        adler = adler32_combine(adler, checksum, length)
    # zlib header 78 01: deflate, 32 KiB window, FLEVEL "fastest", FCHECK (0x7801 % 31 == 0).
    idat = b"".join([b"\x78\x01", *(body for body, _, _ in results), struct.pack(">I", adler)])

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)
    view = memoryview(idat)
    parts = [PNG_SIGNATURE, _chunk(b"IHDR", ihdr)]
    parts += [_chunk(b"IDAT", view[i : i + IDAT_MAX]) for i in range(0, len(idat), IDAT_MAX)]
    parts.append(_chunk(b"IEND", b""))
    return b"".join(parts)
