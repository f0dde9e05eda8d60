"""request -> render faces -> encode: the one function both the CLI and the workers call."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from .cache_key import cache_key
from .request import GltfRef, ImageBackground, RenderRequest

if TYPE_CHECKING:
    from .gltf.model import ImportedScene
    from .render.face_render import CubeRenderer
    from .render.gltf_scene import GpuScene


class SceneSource(Protocol):
    """Where the bytes of stored glTF files come from (the scene store, or the CLI's file)."""

    def read(self, scene_id: str) -> bytes:
        """The file's bytes; KeyError when there is no scene with this id."""
        ...


class SceneNotFound(KeyError):
    """A request names a glTF scene its SceneSource does not have."""

    def __init__(self, scene_id: str) -> None:
        super().__init__(scene_id)
        self.scene_id = scene_id
        self.message = "no scene with this id: upload it with POST /scenes"

    def __str__(self) -> str:
        return f"scene.gltf: {self.message}"


class ImageSource(Protocol):
    """Where the bytes of stored environment images come from (POST /images, or a file)."""

    def read(self, image_id: str) -> bytes:
        """The file's bytes; KeyError when there is no image with this id."""
        ...


class ImageNotFound(KeyError):
    """A request's `background.image` names an image its ImageSource does not have."""

    def __init__(self, image_id: str) -> None:
        super().__init__(image_id)
        self.image_id = image_id
        self.message = "no image with this id: upload it with POST /images"

    def __str__(self) -> str:
        return f"scene.background.image: {self.message}"


@dataclass(frozen=True)
class RenderResult:
    data: bytes
    key: str
    media_type: str
    extension: str
    render_ms: float  # GL work and readback, every level (and a cold scene's import + upload)
    encode_ms: float  # layout and container
    scene_cache: Literal["hit", "miss"] | None = None  # the glTF scene was already uploaded
    upload_ms: float = 0.0  # import + upload of the glTF scene when it was a miss


def encode_levels(
    req: RenderRequest, levels: list[np.ndarray], key_values: dict[str, str] | None = None
) -> bytes:
    if req.format == "ktx2":
        from .encode.ktx2 import encode_ktx2

        return encode_ktx2(
            levels,
            pixel=req.pixel,
            supercompression=req.supercompression,
            seam=req.seam,
            key_values=key_values,
        )
    if req.format == "dds":
        from .encode.dds import encode_dds

        if req.pixel == "astc-4x4":  # validate_request refuses it (no DDS format for ASTC)
            raise ValueError("astc-4x4 has no DDS format")
        return encode_dds(levels, pixel=req.pixel, left_handed=True)
    from .encode.layouts import arrange, faces_zip
    from .encode.png_encode import encode_png

    if req.layout == "faces":
        return faces_zip(levels[0])
    return encode_png(arrange(levels[0], req.layout, req.seam))


def _renderer() -> CubeRenderer:
    from .render.face_render import get_renderer  # GL only once there is work

    return get_renderer()


def summary_body(req: RenderRequest) -> bytes | None:
    """The JSON body a summary (RenderRequest.summary) stands for; None for a full request.
    Lets a caller pass a summary on to another process without parsing the body."""
    return req._source


def set_scene_cache_bytes(nbytes: int) -> None:
    """Bound this process's cache of uploaded glTF scenes (workers call it at start)."""
    cache = _renderer().scenes
    cache.max_bytes = nbytes
    cache.trim()


def cached_scenes() -> list[tuple[str, int | None]]:
    """(id, scene index) of the glTF scenes this process holds on the GPU, oldest first."""
    return [(key[0], key[1]) for key in _renderer().scenes.keys() if isinstance(key, tuple)]


def _loader(ref: GltfRef, scenes: SceneSource | None) -> Callable[[], ImportedScene]:
    from .gltf import import_gltf
    from .limits import default_limits

    def load() -> ImportedScene:
        if scenes is None:
            raise SceneNotFound(ref.id)
        try:
            data = scenes.read(ref.id)
        except KeyError:
            raise SceneNotFound(ref.id) from None
        return import_gltf(data, scene=ref.scene, limits=default_limits(), variant=ref.variant)

    return load


def load_scene(
    renderer: CubeRenderer, ref: GltfRef, scenes: SceneSource | None
) -> tuple[GpuScene, bool]:
    """The uploaded scene `ref` names, from the renderer's LRU or imported from `scenes`."""
    return renderer.scenes.get(scene_cache_key(ref), _loader(ref, scenes))


def scene_cache_key(ref: GltfRef) -> tuple[str, int | None] | tuple[str, int | None, str]:
    """A variant's materials are another import of the file."""
    if ref.variant is None:
        return (ref.id, ref.scene)
    return (ref.id, ref.scene, ref.variant)


def warm_scene(ref: GltfRef, scenes: SceneSource | None) -> str:
    """Put the scene `ref` names into this process's scene cache before a render asks for it
    (SceneCache.warm: hit | imported | too_big | no_room | off); SceneNotFound or GltfError
    as a render would raise them."""
    return _renderer().scenes.warm(scene_cache_key(ref), _loader(ref, scenes))


def set_image_cache_bytes(nbytes: int) -> None:
    """Bound this process's GPU cache of environment images (workers call it at start)."""
    cache = _renderer().sky_images.textures
    cache.max_bytes = nbytes
    cache.trim()


def load_image(renderer: CubeRenderer, bg: ImageBackground, images: ImageSource | None) -> bool:
    """Put the image `bg` names on the GPU (the renderer's LRU, else decoded from `images`);
    True when it was already there."""
    from .images import ImageLimits, read_environment
    from .limits import default_limits

    def read() -> Any:
        if images is None:
            raise ImageNotFound(bg.image)
        try:
            data = images.read(bg.image)
        except KeyError:
            raise ImageNotFound(bg.image) from None
        return read_environment(data, ImageLimits(default_limits().max_image_pixels))

    return renderer.sky_images.load(bg.image, read)


def render_request(
    req: RenderRequest,
    scenes: SceneSource | None = None,
    images: ImageSource | None = None,
    key: str | None = None,
) -> RenderResult:
    """Render and encode a validated request; `scenes` supplies a `scene.gltf` file and
    `images` the file of an image background; `key`, the request's cache key when known."""
    t0 = time.perf_counter()
    renderer = _renderer()
    out_req = req
    from .encode.bcn import SOURCE_PIXEL

    if req.pixel in SOURCE_PIXEL:  # render the texels the blocks are encoded from

        req = req.model_copy(update={"pixel": SOURCE_PIXEL[req.pixel]})
    if isinstance(req.scene.background, ImageBackground):
        load_image(renderer, req.scene.background, images)
    gpu, upload_ms = None, 0.0
    cached: Literal["hit", "miss"] | None = None
    if req.scene.gltf is not None:
        gpu, hit = load_scene(renderer, req.scene.gltf, scenes)
        cached = "hit" if hit else "miss"
        upload_ms = 0.0 if hit else gpu.upload_ms
    if req.filter != "none" or req.format == "sh":  # filtered maps and SH: renderer/ibl
        from .ibl.probe import render_ibl

        out = render_ibl(req, renderer, gltf=gpu)
        t1 = time.perf_counter()
        data = out.document or encode_levels(out_req, out.levels, out.key_values)
    else:
        levels = renderer.render(req, gltf=gpu)
        t1 = time.perf_counter()
        data = encode_levels(out_req, levels)
    t2 = time.perf_counter()
    return RenderResult(
        data=data,
        key=key or cache_key(out_req),
        media_type=req.media_type,
        extension=req.extension,
        render_ms=(t1 - t0) * 1e3,
        encode_ms=(t2 - t1) * 1e3,
        scene_cache=cached,
        upload_ms=upload_ms,
    )
