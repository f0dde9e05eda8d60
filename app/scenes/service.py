"""SceneService: what the scene routes and the render routes call. Upload -> validate (in a
process) -> store; and the checks a request naming `scene.gltf` must pass before rendering."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Any

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError
from starlette.requests import Request

from renderer.limits import RenderLimits
from renderer.request import GltfRef, Scene
from renderer.validate import triangle_count

from ..store.content import ContentStore
from ..uploads.stream import Upload, store_upload, stored_info
from .inspect import SceneInspector
from .source import StoreSceneSource
from .summary import summary
from .upload import receive_upload

log = logging.getLogger("cubeprobe.scenes")

UNKNOWN_ID = "no scene with this id: upload it with POST /scenes"


class SceneNotFound(Exception):
    """GET/HEAD/DELETE of an id that is not stored."""


class ScenesUnavailable(Exception):
    """The scene store's directory could not be opened (see the log); renders of request
    primitives still work."""


class SceneInUse(Exception):
    def __init__(self) -> None:
        super().__init__("an unfinished batch uses this scene; delete it when the batch ends")


class SceneService:
    def __init__(self, store: ContentStore, inspector: SceneInspector, max_scene_bytes: int):
        self.store = store
        self.inspector = inspector
        self.max_scene_bytes = max_scene_bytes
        self.available = False  # until open() succeeded
        # Called with the id after each successful upload (the local pool's warm-up); it must
        # return at once, and its failure never fails the upload.
        self.on_upload: Callable[[str], None] | None = None

    async def open(self) -> None:
        try:
            await asyncio.to_thread(self.store.open_sync)
        except OSError as exc:
            # Like the result store and batches: a bad data directory must not stop renders.
            log.error("scene uploads unavailable: cannot open %s: %s", self.store.root, exc)
            return
        self.available = True
        self.inspector.start()

    def close(self) -> None:
        self.inspector.close()

    def source(self) -> StoreSceneSource:
        return StoreSceneSource(self.store.root)

    async def upload(self, request: Request) -> tuple[dict[str, Any], bool]:
        """(summary, created): stream, hash, validate, store; GltfError for a bad file."""
        if not self.available:
            raise ScenesUnavailable()
        upload = await receive_upload(request, self.store.tmp_path(), self.max_scene_bytes)
        info, created = await store_upload(
            self.store, upload, self.inspector.inspect, _summary, log, "scene"
        )
        self._uploaded(upload.id)  # also for bytes stored already: the pool may not have them
        return info, created

    def _uploaded(self, scene_id: str) -> None:
        if self.on_upload is None:
            return
        try:
            self.on_upload(scene_id)
        except Exception:  # a warm-up is an optimisation: the upload has succeeded
            log.exception("scene warm-up of %s not sent", scene_id[:16])

    async def info_or_none(self, scene_id: str) -> dict[str, Any] | None:
        return await stored_info(self.store, scene_id)

    async def info(self, scene_id: str) -> dict[str, Any]:
        found = await self.info_or_none(scene_id)
        if found is None:
            raise SceneNotFound(scene_id)
        return found

    async def delete(self, scene_id: str) -> None:
        if self.store.pinned(scene_id):
            raise SceneInUse()
        if not await asyncio.to_thread(self.store.delete, scene_id):
            raise SceneNotFound(scene_id)

    async def check_scene(
        self, scene: Scene, limits: RenderLimits, loc: tuple[str | int, ...] = ("scene",)
    ) -> None:
        """A ValidationError located at `scene.gltf...` when the file is not stored, its
        `scene` index does not exist, or its triangles and the request's pass the limit."""
        request_triangles = sum(triangle_count(obj) for obj in scene.objects)
        await self.check_ref(scene.gltf, request_triangles, limits, loc)

    async def check_ref(
        self,
        ref: GltfRef | None,
        request_triangles: int,
        limits: RenderLimits,
        loc: tuple[str | int, ...] = ("scene",),
    ) -> None:
        """check_scene for a scene known only by its reference and its own triangle count
        (a big batch body is expanded in another process and comes back as text)."""
        if ref is None:
            return
        info = await self.info_or_none(ref.id)
        errors = scene_errors(ref, request_triangles, info, limits, loc)
        if errors:
            raise ValidationError.from_exception_data("RenderRequest", errors)


def _summary(upload: Upload, fields: dict[str, Any]) -> dict[str, Any]:
    return summary(upload.id, upload.size, upload.media_type, fields)


def _err(loc: tuple[str | int, ...], msg: str, value: Any) -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError("value_error", msg), loc=loc, input=value)


def scene_errors(
    ref: GltfRef,
    request_triangles: int,
    info: dict[str, Any] | None,
    limits: RenderLimits,
    loc: tuple[str | int, ...],
) -> list[InitErrorDetails]:
    if info is None:
        return [_err((*loc, "gltf"), UNKNOWN_ID, ref.id)]
    count = int(info.get("scenes", 1))
    per_scene: list[int] = list(info.get("scene_triangles") or [])
    if ref.scene is not None and ref.scene >= max(count, 1):
        return [
            _err(
                (*loc, "gltf", "scene"),
                f"the file has {count} scene(s): use 0..{max(count, 1) - 1} or null",
                ref.scene,
            )
        ]
    variant_error = _variant_error(ref, info, loc)
    if variant_error is not None:
        return [variant_error]
    index = ref.scene if ref.scene is not None else int(info.get("default_scene", 0))
    file_triangles = per_scene[index] if index < len(per_scene) else int(info["triangles"])
    total = file_triangles + request_triangles
    if total > limits.max_triangles:
        return [
            _err(
                (*loc, "gltf"),
                f"{total} triangles in all ({file_triangles} in the file), at most "
                f"{limits.max_triangles}",
                total,
            )
        ]
    return []


def _variant_error(
    ref: GltfRef, info: dict[str, Any], loc: tuple[str | int, ...]
) -> InitErrorDetails | None:
    """scene.gltf.variant must be one of the file's KHR_materials_variants names (a summary
    stored before they were listed has none to check: the import checks it then)."""
    if ref.variant is None or "variants" not in info:
        return None
    names = [str(n) for n in info["variants"]]
    if not names:
        msg = "the file has no KHR_materials_variants variants: leave the field out"
    elif ref.variant not in names:
        msg = f"no variant {ref.variant!r} in the file; its variants: {', '.join(names)}"
    else:
        return None
    return _err((*loc, "gltf", "variant"), msg, ref.variant)
