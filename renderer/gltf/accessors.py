"""Accessors and bufferViews: bounds-checked reads of every component type, byteStride,
normalized integers (KHR_mesh_quantization) and sparse substitution."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import meshopt
from .container import Container
from .jsonpath import Obj, array, as_index, boolean, integer, obj, string
from .model import GltfError

COMPONENTS: dict[int, np.dtype[Any]] = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
INDEX_TYPES = (5121, 5123, 5125)


class Accessors:
    """Reads accessors of one file, each at most once."""

    def __init__(self, container: Container, max_elements: int) -> None:
        self.c = container
        self.doc = container.doc
        self.max_elements = max_elements  # bound on count for data the file does not hold
        self._views: dict[int, bytes] = {}
        self._cache: dict[tuple[int, bool], np.ndarray] = {}
        self._n_accessors = len(array(self.doc, "accessors", ""))
        self.decoded: dict[int, Any] = {}  # images decoded ahead (images.prefetch)

    def header(self, ref: Any, path: str) -> tuple[int, Obj, int, str]:
        """(index, accessor json, count, type) without reading any data."""
        i = as_index(ref, self._n_accessors, path, "accessors")
        where = f"accessors[{i}]"
        acc = obj(self.doc["accessors"][i], where)
        count = integer(acc, "count", where, lo=1)
        kind = string(acc, "type", where)
        if kind not in WIDTHS:
            raise GltfError(f"{where}.type", f"unknown accessor type {kind!r}")
        comp = integer(acc, "componentType", where)
        if comp not in COMPONENTS:
            raise GltfError(f"{where}.componentType", f"unknown component type {comp}")
        return i, acc, count, kind

    def view(self, ref: Any, path: str) -> tuple[bytes, int | None]:
        """A bufferView's bytes (meshopt-decoded where the view is compressed) and stride."""
        views = array(self.doc, "bufferViews", "")
        v = as_index(ref, len(views), path, "bufferViews")
        where = f"bufferViews[{v}]"
        bv = obj(views[v], where)
        stride = bv.get("byteStride")
        if stride is not None:
            stride = integer(bv, "byteStride", where, lo=4)
            if stride > 252 or stride % 4:
                raise GltfError(f"{where}.byteStride", "must be a multiple of 4 in [4, 252]")
        if v not in self._views:
            length = integer(bv, "byteLength", where, lo=1)
            ext = (bv.get("extensions") or {}) if isinstance(bv.get("extensions"), dict) else {}
            if "EXT_meshopt_compression" in ext:
                self._views[v] = meshopt.decode_view(self, bv, where, length)
            else:
                self._views[v] = self.slice(bv, where, length)
        return self._views[v], stride

    def slice(self, spec: Obj, where: str, length: int) -> bytes:
        """`length` bytes of buffer `spec.buffer` from `spec.byteOffset`, bounds-checked."""
        b = as_index(spec.get("buffer"), len(self.c.buffers), f"{where}.buffer", "buffers")
        offset = integer(spec, "byteOffset", where, default=0)
        data = self.c.buffers[b]
        if data is None:
            raise GltfError(where, f"buffers[{b}] is a meshopt fallback buffer without data")
        if offset + length > len(data):
            raise GltfError(
                where,
                f"bytes {offset}..{offset + length} run past buffers[{b}] ({len(data)} bytes)",
            )
        return data[offset : offset + length]

    def read(self, ref: Any, path: str, *, as_float: bool = True) -> np.ndarray:
        """(count, width) array: float32 (normalized ints mapped per the spec) or the raw ints."""
        i, acc, count, kind = self.header(ref, path)
        key = (i, as_float)
        if key not in self._cache:
            raw = self._read_raw(i, acc, count, kind)
            self._cache[key] = _to_float(raw, acc, i) if as_float else raw
        return self._cache[key]

    def _read_raw(self, i: int, acc: Obj, count: int, kind: str) -> np.ndarray:
        where = f"accessors[{i}]"
        dtype = COMPONENTS[acc["componentType"]]
        width = WIDTHS[kind]
        elem = dtype.itemsize * width
        if "bufferView" in acc:
            data, stride = self.view(acc["bufferView"], f"{where}.bufferView")
            offset = integer(acc, "byteOffset", where, default=0)
            if offset % dtype.itemsize:
                raise GltfError(f"{where}.byteOffset", "is not a multiple of the component size")
            step = stride or elem
            if stride is not None and stride < elem:
                raise GltfError(where, f"byteStride {stride} is smaller than an element ({elem})")
            end = offset + step * (count - 1) + elem
            if end > len(data):
                raise GltfError(
                    where, f"{count} elements need {end} bytes of a {len(data)}-byte bufferView"
                )
            rows = np.frombuffer(data, np.uint8, count=end - offset, offset=offset)
            strided = np.lib.stride_tricks.as_strided(rows, shape=(count, elem), strides=(step, 1))
            out = np.ascontiguousarray(strided).view(dtype).reshape(count, width)
        else:
            if count > self.max_elements:
                raise GltfError(f"{where}.count", f"{count} exceeds the limit {self.max_elements}")
            out = np.zeros((count, width), dtype)
        if "sparse" in acc:
            out = out.copy()  # the bufferView's bytes are read-only and shared
            self._apply_sparse(out, obj(acc["sparse"], f"{where}.sparse"), f"{where}.sparse")
        return out

    def _apply_sparse(self, out: np.ndarray, sparse: Obj, where: str) -> None:
        n = integer(sparse, "count", where, lo=1)
        if n > len(out):
            raise GltfError(f"{where}.count", f"{n} exceeds the accessor's count {len(out)}")
        ind = obj(sparse.get("indices"), f"{where}.indices")
        comp = integer(ind, "componentType", f"{where}.indices")
        if comp not in INDEX_TYPES:
            raise GltfError(f"{where}.indices.componentType", "must be 5121, 5123 or 5125")
        idx = self._tight(ind, f"{where}.indices", COMPONENTS[comp], n, 1).ravel().astype(np.int64)
        if np.any(np.diff(idx) <= 0):
            raise GltfError(f"{where}.indices", "must be strictly increasing")
        if idx[-1] >= len(out):
            raise GltfError(f"{where}.indices", f"index {idx[-1]} >= accessor count {len(out)}")
        val = obj(sparse.get("values"), f"{where}.values")
        out[idx] = self._tight(val, f"{where}.values", out.dtype, n, out.shape[1])

    def _tight(self, spec: Obj, where: str, dtype: np.dtype[Any], n: int, width: int) -> np.ndarray:
        data, _ = self.view(spec.get("bufferView"), f"{where}.bufferView")
        offset = integer(spec, "byteOffset", where, default=0)
        need = offset + n * width * dtype.itemsize
        if need > len(data):
            raise GltfError(where, f"needs {need} bytes of a {len(data)}-byte bufferView")
        return np.frombuffer(data, dtype, count=n * width, offset=offset).reshape(n, width)

    def indices(self, ref: Any, path: str, vertex_count: int) -> np.ndarray:
        i, acc, _, kind = self.header(ref, path)
        if kind != "SCALAR" or acc["componentType"] not in INDEX_TYPES:
            raise GltfError(path, "indices must be SCALAR unsigned byte, short or int")
        if boolean(acc, "normalized", f"accessors[{i}]", False):
            raise GltfError(path, "indices must not be normalized")
        idx = self.read(ref, path, as_float=False).ravel().astype(np.uint32)
        if len(idx) and int(idx.max()) >= vertex_count:
            bad = int(np.argmax(idx >= vertex_count))
            raise GltfError(
                path, f"index {int(idx[bad])} at position {bad} >= vertex count {vertex_count}"
            )
        return idx


def normalize_ints(raw: np.ndarray) -> np.ndarray:
    """glTF's normalized-integer decoding: unsigned c / max, signed max(c / max, -1)."""
    info = np.iinfo(raw.dtype)
    out = raw.astype(np.float32) / np.float32(info.max)
    return np.maximum(out, np.float32(-1.0)) if info.min < 0 else out


def _to_float(raw: np.ndarray, acc: Obj, i: int) -> np.ndarray:
    if raw.dtype == np.float32:
        if not np.all(np.isfinite(raw)):
            raise GltfError(f"accessors[{i}]", "holds NaN or infinite values")
        return raw
    if boolean(acc, "normalized", f"accessors[{i}]", False):
        return normalize_ints(raw)
    return raw.astype(np.float32)
