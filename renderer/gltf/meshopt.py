"""EXT_meshopt_compression bufferViews.

Decoded with the PyPI `meshoptimizer` package (a binding of the reference C++ decoder,
zeux/meshoptimizer); tests check it against BoxMeshopt's known cube. If decoding fails,
the view's own (fallback) buffer is used where it holds data; otherwise the file is refused
with a GltfError naming the extension.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .container import Container
from .jsonpath import Obj, as_index, integer, obj, string
from .model import GltfError

EXT = "EXT_meshopt_compression"
MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL")


class ViewReader(Protocol):
    """What decoding needs of the file's reader (accessors.Accessors, which imports this)."""

    c: Container
    max_elements: int

    def slice(self, spec: Obj, where: str, length: int) -> bytes: ...


def decode_view(acc: ViewReader, bv: Obj, where: str, length: int) -> bytes:
    path = f"{where}.extensions.{EXT}"
    ext = obj(bv["extensions"][EXT], path)
    count = integer(ext, "count", path, lo=1)
    stride = integer(ext, "byteStride", path, lo=1)
    mode = string(ext, "mode", path)
    filt = string(ext, "filter", path, default="NONE")
    if mode not in MODES:
        raise GltfError(f"{path}.mode", f"unknown mode {mode!r}")
    if filt not in FILTERS:
        raise GltfError(f"{path}.filter", f"unknown filter {filt!r}")
    if count > acc.max_elements or count * stride != length:
        raise GltfError(path, f"count {count} x byteStride {stride} must equal byteLength {length}")
    src = acc.slice(ext, path, integer(ext, "byteLength", path, lo=1))
    try:
        return _decode(src, count, stride, mode, filt)
    except GltfError:
        raise
    except Exception as exc:  # the decoder's own errors: corrupt or unsupported stream
        reason = str(exc)
    own = as_index(bv.get("buffer"), len(acc.c.buffers), f"{where}.buffer", "buffers")
    if acc.c.buffers[own] is not None:
        acc.c.warnings.append(f"{where}: {EXT} did not decode ({reason}); used the fallback")
        return acc.slice(bv, where, length)
    raise GltfError(path, f"{EXT} data does not decode and there is no fallback ({reason})")


def _decode(src: bytes, count: int, stride: int, mode: str, filt: str) -> bytes:
    import meshoptimizer

    if mode == "ATTRIBUTES" and (stride % 4 or stride > 256):
        raise ValueError("ATTRIBUTES needs a byteStride that is a multiple of 4, at most 256")
    if mode != "ATTRIBUTES" and stride not in (2, 4):
        raise ValueError(f"{mode} needs byteStride 2 or 4")
    # The C decoders only assert these (asserts are compiled out): checked here, or a hostile
    # file could make them write past the destination.
    if mode == "TRIANGLES" and count % 3:
        raise ValueError("TRIANGLES needs a count that is a multiple of 3")
    if filt != "NONE" and mode != "ATTRIBUTES":
        raise ValueError(f"filter {filt} applies only to ATTRIBUTES")
    if (filt == "OCTAHEDRAL" and stride not in (4, 8)) or (filt == "QUATERNION" and stride != 8):
        raise ValueError(f"filter {filt} does not allow byteStride {stride}")
    # The package's public decoders: a vertex buffer into `count` elements of `stride`
    # bytes; indices into uint32 (count of them, each decoded `stride` wide: the first
    # count x stride bytes hold them).
    if mode == "ATTRIBUTES":
        elements = np.dtype((np.void, stride))
        out = meshoptimizer.decode_vertex_buffer(count, stride, src, dtype=elements)
    elif mode == "TRIANGLES":
        out = meshoptimizer.decode_index_buffer(count, stride, src)
    else:
        out = meshoptimizer.decode_index_sequence(count, stride, src)
    out = out.view(np.uint8).ravel()[: count * stride]
    if filt != "NONE":
        apply = {
            "OCTAHEDRAL": meshoptimizer.decode_filter_oct,
            "QUATERNION": meshoptimizer.decode_filter_quat,
            "EXPONENTIAL": meshoptimizer.decode_filter_exp,
        }[filt]
        out = np.ascontiguousarray(apply(out, count, stride)).view(np.uint8).ravel()
    if out.nbytes != count * stride:
        raise ValueError(f"decoded {out.nbytes} bytes, expected {count * stride}")
    return out.tobytes()
