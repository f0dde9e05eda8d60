"""ImageService: what the image routes and the render routes call. Upload -> validate (the
header against the limits first, then a full decode, in a child process) -> store; and the check a
request with an image background must pass before rendering.

The store is the scene store's class (content-addressed files with a summary beside each,
LRU-bounded), rooted at `<data_dir>/images`."""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Callable
from typing import Any

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError
from starlette.requests import Request

from renderer.request import ImageBackground, Scene

from ..scenes.inspect import SceneInspector
from ..scenes.source import StoreSceneSource
from ..store.content import ContentStore
from ..uploads.stream import Upload, store_upload, stored_info
from .upload import receive_image

log = logging.getLogger("cubeprobe.images")

UNKNOWN_ID = "no image with this id: upload it with POST /images"


class ImageNotFound(Exception):
    """GET of an id that is not stored."""


class ImagesUnavailable(Exception):
    """The image store's directory could not be opened (see the log)."""


def image_url(image_id: str) -> str:
    return f"/images/{image_id}"


def _summary(upload: Upload, fields: dict[str, Any]) -> dict[str, Any]:
    return {
        "id": upload.id,
        "url": image_url(upload.id),
        "file_url": f"{image_url(upload.id)}/file",
        "bytes": upload.size,
        "media_type": upload.media_type,
        **fields,
    }


class ImageService:
    def __init__(
        self, store: ContentStore, inspector: SceneInspector, max_image_bytes: int
    ) -> None:
        self.store = store
        self.inspector = inspector  # decodes in a child process (app/images/inspect.py)
        self.max_image_bytes = max_image_bytes
        self.available = False
        # Called with the id after each successful upload (a remote replica stages it for
        # its workers); it must return at once, and its failure never fails the upload.
        self.on_upload: Callable[[str], None] | None = None

    async def open(self) -> None:
        try:
            await asyncio.to_thread(self.store.open_sync)
        except OSError as exc:
            log.error("image uploads unavailable: cannot open %s: %s", self.store.root, exc)
            return
        self.available = True  # the validator process starts on the first upload

    def close(self) -> None:
        self.inspector.close()

    def source(self) -> StoreSceneSource:
        return StoreSceneSource(self.store.root)

    async def upload(self, request: Request) -> tuple[dict[str, Any], bool]:
        """(summary, created): stream, hash, validate, store; ImageError for a bad file."""
        if not self.available:
            raise ImagesUnavailable()
        upload = await receive_image(request, self.store.tmp_path(), self.max_image_bytes)
        stored = await store_upload(
            self.store, upload, self.inspector.inspect, _summary, log, "image"
        )
        if self.on_upload is not None:
            try:
                self.on_upload(upload.id)
            except Exception:  # staging is an optimisation: the upload has succeeded
                log.exception("image %s not staged", upload.id[:16])
        return stored

    async def info_or_none(self, image_id: str) -> dict[str, Any] | None:
        return await stored_info(self.store, image_id)

    async def info(self, image_id: str) -> dict[str, Any]:
        found = await self.info_or_none(image_id)
        if found is None:
            raise ImageNotFound(image_id)
        return found

    async def check_scene_data(self, scene: dict[str, Any] | str) -> None:
        """check_scene for a batch's scene as stored (its JSON, or the parsed object): only
        its background is read."""
        data = json.loads(scene) if isinstance(scene, str) else scene
        bg = data.get("background") if isinstance(data, dict) else None
        if isinstance(bg, dict) and bg.get("type") == "image":
            await self.check_scene(Scene(background=ImageBackground.model_validate(bg)))

    async def check_scene(self, scene: Scene, loc: tuple[str | int, ...] = ("scene",)) -> None:
        """A ValidationError at `scene.background.image` when the image is not stored, or at
        `scene.background.seam` when a non-default seam is given for an equirect image."""
        bg = scene.background
        if not isinstance(bg, ImageBackground):
            return
        info = await self.info_or_none(bg.image)
        where = (*loc, "background", "image")  # pydantic's loc: the union's tag, then field
        if info is None:
            raise _invalid((*where, "image"), UNKNOWN_ID, bg.image)
        if info.get("layout") == "equirect" and bg.seam != "fov":
            raise _invalid(
                (*where, "seam"), "applies to cross and strip images only: keep 'fov'", bg.seam
            )


def _invalid(loc: tuple[str | int, ...], msg: str, value: Any) -> ValidationError:
    err = InitErrorDetails(type=PydanticCustomError("value_error", msg), loc=loc, input=value)
    return ValidationError.from_exception_data("RenderRequest", [err])
