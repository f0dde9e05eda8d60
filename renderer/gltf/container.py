"""The file container: GLB header and chunks or glTF JSON, and where bytes come from.

Bytes come only from the GLB binary chunk or `data:` URIs; any other URI (http(s):, file:,
relative paths) is refused unless the caller passes `resolve` (the CLI, for a .gltf beside
its files on the same machine).
"""

from __future__ import annotations

import base64
import binascii
import json
import struct
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .jsonpath import Obj, array, boolean, extension, integer, obj, string
from .model import GltfError

GLB_MAGIC = 0x46546C67
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
MAX_JSON_DEPTH = 64

Resolver = Callable[[str], bytes]


@dataclass
class Container:
    doc: Obj
    buffers: list[bytes | None]  # None: a meshopt fallback buffer that holds no data
    resolve: Resolver | None = None
    warnings: list[str] = field(default_factory=list)

    def read_uri(self, uri: str, path: str) -> bytes:
        return read_uri(uri, path, self.resolve)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _parse_json(raw: bytes, path: str) -> Obj:
    try:
        text = raw.decode("utf-8-sig")
        doc = json.loads(text, parse_constant=_reject_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise GltfError(path, f"is not valid UTF-8 JSON ({exc})") from None
    _check_depth(doc, path)
    return obj(doc, path)


def _check_depth(doc: Any, path: str) -> None:
    """Refuses absurd nesting (nothing in glTF nests deeper than a few levels), iteratively."""
    stack = [(doc, 0)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_JSON_DEPTH:
            raise GltfError(path, f"nests deeper than {MAX_JSON_DEPTH} levels")
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)


def split_glb(data: bytes) -> tuple[Obj, bytes | None]:
    if len(data) < 20:
        raise GltfError("glb", "shorter than a GLB header and one chunk header")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC:
        raise GltfError("glb.magic", "not a GLB file")
    if version != 2:
        raise GltfError("glb.version", f"version {version} is not glTF 2")
    if length != len(data):
        raise GltfError("glb.length", f"header says {length} bytes, the file has {len(data)}")
    offset, chunk = 12, 0
    json_doc: Obj | None = None
    body: bytes | None = None
    while offset < length:
        where = f"glb.chunks[{chunk}]"
        if offset + 8 > length:
            raise GltfError(where, "truncated chunk header")
        size, kind = struct.unpack_from("<II", data, offset)
        start = offset + 8
        if size > length - start:
            raise GltfError(f"{where}.chunkLength", f"{size} bytes run past the end of the file")
        if chunk == 0:
            if kind != CHUNK_JSON:
                raise GltfError(f"{where}.chunkType", "the first chunk must be JSON")
            json_doc = _parse_json(data[start : start + size], "glb.json")
        elif kind == CHUNK_BIN:
            if chunk != 1:
                raise GltfError(f"{where}.chunkType", "the BIN chunk must be the second chunk")
            body = data[start : start + size]
        elif kind == CHUNK_JSON:
            raise GltfError(f"{where}.chunkType", "a second JSON chunk")
        # Other chunk types must be ignored (glTF 2.0, GLB chunks).
        offset = start + size  # chunk lengths include their padding
        chunk += 1
    if json_doc is None:
        raise GltfError("glb.chunks[0]", "missing JSON chunk")
    return json_doc, body


def read_uri(uri: str, path: str, resolve: Resolver | None) -> bytes:
    if uri.startswith("data:"):
        head, sep, payload = uri.partition(",")
        if not sep:
            raise GltfError(path, "malformed data: URI (no comma)")
        try:
            if head.endswith(";base64"):
                return base64.b64decode(payload, validate=True)
            return urllib.parse.unquote_to_bytes(payload)
        except (binascii.Error, ValueError) as exc:
            raise GltfError(path, f"malformed base64 in data: URI ({exc})") from None
    scheme = urllib.parse.urlsplit(uri).scheme
    if resolve is None or scheme or uri.startswith(("/", "\\")):
        raise GltfError(
            path,
            "external URIs are not allowed: buffers and images must be in the GLB binary "
            f"chunk or data: URIs ({uri[:60]!r})",
        )
    try:
        return resolve(urllib.parse.unquote(uri))
    except GltfError:
        raise
    except Exception as exc:  # whatever the caller's file access raises
        raise GltfError(path, f"cannot read {uri[:60]!r}: {exc}") from None


def open_container(data: bytes, resolve: Resolver | None = None) -> Container:
    if data[:4] == b"glTF":
        doc, body = split_glb(data)
    else:
        doc, body = _parse_json(data, "json"), None
    asset = obj(doc.get("asset"), "asset") if "asset" in doc else None
    if asset is None:
        raise GltfError("asset", "is required")
    version = string(asset, "version", "asset")
    if not version.startswith("2."):
        raise GltfError("asset.version", f"{version!r} is not glTF 2.x")
    buffers: list[bytes | None] = []
    for i, raw in enumerate(array(doc, "buffers", "")):
        where = f"buffers[{i}]"
        buf = obj(raw, where)
        length = integer(buf, "byteLength", where, lo=1)
        meshopt = extension(buf, "EXT_meshopt_compression", where)
        if "uri" in buf:
            content = read_uri(string(buf, "uri", where), f"{where}.uri", resolve)
        elif i == 0 and body is not None:
            content = body
        elif meshopt is not None and boolean(
            meshopt, "fallback", f"{where}.extensions.EXT_meshopt_compression", False
        ):
            buffers.append(None)
            continue
        else:
            raise GltfError(where, "has no uri and is not the GLB binary chunk")
        if len(content) < length:
            raise GltfError(
                f"{where}.byteLength", f"is {length} but the data holds {len(content)} bytes"
            )
        buffers.append(content[:length])
    return Container(doc=doc, buffers=buffers, resolve=resolve)
