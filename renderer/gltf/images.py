"""Images: PNG, JPEG and WebP via Pillow, KTX2 (KHR_texture_basisu) via `ktx2`; each is
size-checked from its header before decoding; a file's Pillow images decoded in threads
where they fit the limits together (prefetch)."""

from __future__ import annotations

import io
import os
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from PIL import Image, UnidentifiedImageError

from . import ktx2
from .accessors import Accessors
from .jsonpath import item, string
from .model import GltfError

FORMATS = {"image/png": "PNG", "image/jpeg": "JPEG", "image/webp": "WEBP"}


def image_bytes(acc: Accessors, index: int) -> tuple[bytes, str]:
    where = f"images[{index}]"
    img = item(acc.doc, "images", index, where)
    if "bufferView" in img:
        if "uri" in img:
            raise GltfError(where, "has both uri and bufferView")
        data, _ = acc.view(img["bufferView"], f"{where}.bufferView")
        string(img, "mimeType", where)  # required with a bufferView
    elif "uri" in img:
        data = acc.c.read_uri(string(img, "uri", where), f"{where}.uri")
    else:
        raise GltfError(where, "has neither uri nor bufferView")
    return data, where


def _open(data: bytes) -> Image.Image:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        return Image.open(io.BytesIO(data), formats=list(FORMATS.values()))


def _decoded(im: Image.Image) -> np.ndarray:
    im.load()
    return _rgba8(im)


def prefetch(acc: Accessors, indices: list[int], max_pixels: int, budget: int) -> None:
    """Decode the images `indices` in threads (Pillow's decoders release the GIL), kept in
    `acc.decoded` for decode_image, which still makes every check in its order and raises
    a failed decode's error only when the image is used. Only when all of them fit
    `max_pixels` each and `budget` together (from their headers), as they must to be used:
    else none, and decode_image decodes each as it comes."""
    todo: dict[int, Image.Image] = {}
    total = 0
    for i in indices:
        try:
            im = _open(image_bytes(acc, i)[0])
        except Exception:  # decode_image raises it in its own words, if the image is used
            continue
        w, h = im.size
        total += w * h
        if w * h > max_pixels or total > budget:
            return
        todo[i] = im
    if len(todo) < 2:
        return

    def one(im: Image.Image) -> np.ndarray | Exception:
        try:
            return _decoded(im)
        except Exception as exc:  # kept for decode_image to report
            return exc

    with ThreadPoolExecutor(max_workers=min(len(todo), os.cpu_count() or 1)) as pool:
        for i, result in zip(todo, pool.map(one, todo.values()), strict=True):
            acc.decoded[i] = result


def decode_image(acc: Accessors, index: int, max_pixels: int, budget: int) -> np.ndarray:
    """(H, W, 4) uint8 RGBA, top row first. The format is sniffed from the bytes (files often
    mislabel mimeType) but must be one glTF allows. `budget`: texels left for this file's
    images together (MAX_TOTAL_TEXTURE_PIXELS), also checked before decoding."""
    data, where = image_bytes(acc, index)
    if _is_ktx2(acc, index, data):
        head = ktx2.read_header(data, where)
        _check_size(head.width, head.height, where, max_pixels, budget)
        return ktx2.transcode(data, head, where)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = _open(data)
            w, h = im.size  # from the header: nothing is decoded yet
            _check_size(w, h, where, max_pixels, budget)
            done = acc.decoded.pop(index, None)
            if isinstance(done, Exception):
                raise done
            rgba = done if done is not None else _decoded(im)
    except Image.DecompressionBombError as exc:
        # Pillow's own guard (above 2 x Image.MAX_IMAGE_PIXELS) fires while opening, before
        # ours can see the size: also a refusal before any decoding.
        raise GltfError(where, f"{exc}; the limit is {max_pixels} (MAX_TEXTURE_PIXELS)") from None
    except GltfError:
        raise
    except UnidentifiedImageError:  # its message holds the repr of our BytesIO (an address)
        raise GltfError(where, "is not a PNG, JPEG or WebP image (no known signature)") from None
    except Exception as exc:  # Pillow raises many types for corrupt or unsupported data
        raise GltfError(where, f"is not a decodable PNG, JPEG or WebP image ({exc})") from None
    return np.ascontiguousarray(rgba)


def check_total_texels(acc: Accessors, count: int, budget: int, max_pixels: int) -> None:
    """All the file's images together within `budget` texels, from their headers, before
    the first one is decoded (decoding them in turn would pay for all but the last). An
    image whose header cannot be read is left to decode_image, which names it if it is used;
    one that alone passes `max_pixels` is named for that limit, the more precise one."""
    total = 0
    for index in range(count):
        try:
            data, where = image_bytes(acc, index)
            if _is_ktx2(acc, index, data):
                head = ktx2.read_header(data, where)
                w, h = head.width, head.height
            else:
                w, h = _open(data).size
        except Exception:  # unreadable: refused by decode_image when a material uses it
            continue
        total += w * h
        if total > budget:
            if w * h > max_pixels:
                raise GltfError(where, _too_big(w, h, max_pixels))
            raise GltfError(
                where,
                f"{w}x{h} texels pass the file's texture budget of {budget} "
                "(MAX_TOTAL_TEXTURE_PIXELS, all images together)",
            )


def _is_ktx2(acc: Accessors, index: int, data: bytes) -> bool:
    return ktx2.is_ktx2(data) or acc.doc["images"][index].get("mimeType") == "image/ktx2"


def _check_size(w: int, h: int, where: str, max_pixels: int, budget: int) -> None:
    if w * h > max_pixels:
        raise GltfError(where, _too_big(w, h, max_pixels))
    if w * h > budget:
        raise GltfError(
            where,
            f"{w}x{h} texels pass what is left of the file's texture budget "
            "(MAX_TOTAL_TEXTURE_PIXELS, all images together)",
        )
    if w < 1 or h < 1:
        raise GltfError(where, "has no texels")


def _too_big(w: int, h: int, max_pixels: int) -> str:
    return f"{w}x{h} texels exceed the limit of {max_pixels} (MAX_TEXTURE_PIXELS)"


def _rgba8(im: Image.Image) -> np.ndarray:
    if im.mode.startswith("I;16") or im.mode == "I":
        # 16-bit grey: Pillow's convert() would clip to 255; keep the high byte instead.
        grey = (np.asarray(im).astype(np.uint32) >> 8).clip(0, 255).astype(np.uint8)
        return np.stack([grey, grey, grey, np.full_like(grey, 255)], axis=-1)
    return np.asarray(im.convert("RGBA"), dtype=np.uint8)
