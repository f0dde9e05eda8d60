"""glTF files named on the command line: read them, make them self-contained, give them ids.

A request file's `"gltf"` may be a path (relative to the request file) instead of an id; a
`.gltf` with its `.bin` and images beside it is packed here into one self-contained glTF
(every relative URI becomes a `data:` URI) so that the CLI renders, and a server stores,
exactly the same bytes under exactly the same id (the SHA-256 hex of those bytes). A file
that is already self-contained (a GLB, or a glTF with only `data:` URIs) is used as it is.
The packing is hand-written: it is a few lines of JSON rewriting, and the importer, not this
module, validates the result.
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlparse

from .request import IMAGE_ID_PATTERN, SCENE_ID_PATTERN

GLB_MEDIA, GLTF_MEDIA = "model/gltf-binary", "model/gltf+json"
SCENE_SUFFIXES = (".glb", ".gltf")
_IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
_IMAGE_TYPES |= {".webp": "image/webp", ".ktx2": "image/ktx2"}


class SceneFileError(ValueError):
    """A scene file the CLI cannot read or pack (missing neighbour, bad JSON)."""


@dataclass(frozen=True)
class SceneFile:
    scene_id: str
    data: bytes
    media_type: str


def scene_id_of(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _relative_file(base: Path, uri: str, where: str) -> Path:
    parsed = urlparse(uri)
    if parsed.scheme or uri.startswith("/"):
        raise SceneFileError(f"{where}: {uri!r} is not a relative file URI")
    return base / unquote(parsed.path)


def _data_uri(path: Path, media: str, where: str) -> str:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SceneFileError(f"{where}: cannot read {path}: {exc.strerror or exc}") from None
    return f"data:{media};base64,{base64.b64encode(raw).decode('ascii')}"


def pack_gltf(text: bytes, base: Path) -> bytes:
    """The glTF JSON with every relative buffer and image URI inlined as a data: URI; the
    input bytes unchanged when there is none."""
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise SceneFileError(f"not a glTF JSON file: {exc}") from None
    if not isinstance(doc, dict):
        raise SceneFileError("not a glTF JSON file: the top level is not an object")
    changed = False
    for kind in ("buffers", "images"):
        entries = doc.get(kind)
        if not isinstance(entries, list):
            continue
        for i, entry in enumerate(entries):
            uri = entry.get("uri") if isinstance(entry, dict) else None
            if not isinstance(uri, str) or uri.startswith("data:"):
                continue
            where = f"{kind}[{i}].uri"
            path = _relative_file(base, uri, where)
            if kind == "buffers":
                media = "application/octet-stream"
            else:
                media = entry.get("mimeType") or _IMAGE_TYPES.get(path.suffix.lower(), "")
                if not media:
                    raise SceneFileError(f"{where}: unknown image type {path.suffix!r}")
            entry["uri"] = _data_uri(path, media, where)
            changed = True
    if not changed:
        return text
    return json.dumps(doc, separators=(",", ":"), ensure_ascii=False).encode()


def load_scene_file(path: Path) -> SceneFile:
    """A .glb as it is, a .gltf packed; raises SceneFileError or OSError."""
    raw = Path(path).read_bytes()
    if raw[:4] == b"glTF":
        return SceneFile(scene_id_of(raw), raw, GLB_MEDIA)
    data = pack_gltf(raw, Path(path).parent)
    return SceneFile(scene_id_of(data), data, GLTF_MEDIA)


def is_scene_path(name: str) -> bool:
    return Path(name).suffix.lower() in SCENE_SUFFIXES


def resolve_scene_paths(data: dict[str, Any], base: Path) -> dict[str, SceneFile]:
    """Replace a path in `data["scene"]["gltf"]` (the short form, or the long form's "id")
    by the file's id; returns the files read, by id. An id stays as it is."""
    scene = data.get("scene")
    if not isinstance(scene, dict):
        return {}
    ref = scene.get("gltf")
    holder, key = (scene, "gltf") if isinstance(ref, str) else (ref, "id")
    if not isinstance(holder, dict):
        return {}
    value = holder.get(key)
    if not isinstance(value, str) or re.fullmatch(SCENE_ID_PATTERN, value):
        return {}
    try:
        found = load_scene_file(base / value)
    except OSError as exc:
        raise SceneFileError(f"scene.gltf: cannot read {value}: {exc.strerror or exc}") from None
    holder[key] = found.scene_id
    return {found.scene_id: found}


IMAGE_MEDIA_TYPES = {"hdr": "image/vnd.radiance", "exr": "image/x-exr", "png": "image/png"}


def resolve_image_path(data: dict[str, Any], base: Path) -> dict[str, SceneFile]:
    """Replace a path in `data["scene"]["background"]["image"]` by the image file's id (its
    SHA-256 hex); returns the file read, by id, with its media type from its magic bytes.
    An id stays as it is."""
    from .images.header import sniff_format

    scene = data.get("scene")
    bg = scene.get("background") if isinstance(scene, dict) else None
    if not isinstance(bg, dict) or bg.get("type") != "image":
        return {}
    value = bg.get("image")
    if not isinstance(value, str) or re.fullmatch(IMAGE_ID_PATTERN, value):
        return {}
    try:
        raw = (base / value).read_bytes()
    except OSError as exc:
        raise SceneFileError(
            f"scene.background.image: cannot read {value}: {exc.strerror or exc}"
        ) from None
    fmt = sniff_format(raw[:16])
    if fmt is None:
        raise SceneFileError(f"scene.background.image: {value} is not a .hdr, .exr or PNG file")
    image_id = scene_id_of(raw)
    bg["image"] = image_id
    return {image_id: SceneFile(image_id, raw, IMAGE_MEDIA_TYPES[fmt])}


@dataclass(frozen=True)
class MemorySceneSource:
    """A renderer.pipeline SceneSource (and ImageSource) over the files the CLI read."""

    files: dict[str, SceneFile]

    def read(self, scene_id: str) -> bytes:
        return self.files[scene_id].data
