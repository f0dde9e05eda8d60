"""Images: PNG, JPEG and WebP via Pillow, KTX2 (KHR_texture_basisu) via `ktx2`; each is
size-checked from its header before decoding."""

from __future__ import annotations

import io
import warnings

import numpy as np
from PIL import Image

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


def decode_image(acc: Accessors, index: int, max_pixels: int, budget: int) -> np.ndarray:
    """(H, W, 4) uint8 RGBA, top row first. The format is sniffed from the bytes (files often
    mislabel mimeType) but must be one glTF allows. `budget`: texels left for this file's
    images together (MAX_TOTAL_TEXTURE_PIXELS), also checked before decoding."""
    data, where = image_bytes(acc, index)
    if ktx2.is_ktx2(data) or acc.doc["images"][index].get("mimeType") == "image/ktx2":
        head = ktx2.read_header(data, where)
        _check_size(head.width, head.height, where, max_pixels, budget)
        return ktx2.transcode(data, head, where)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(io.BytesIO(data), formats=list(FORMATS.values()))
            w, h = im.size  # from the header: nothing is decoded yet
            _check_size(w, h, where, max_pixels, budget)
            im.load()
            rgba = _rgba8(im)
    except Image.DecompressionBombError as exc:
        # Pillow's own guard (above 2 x Image.MAX_IMAGE_PIXELS) fires while opening, before
        # ours can see the size: also a refusal before any decoding.
        raise GltfError(where, f"{exc}; the limit is {max_pixels} (MAX_TEXTURE_PIXELS)") from None
    except GltfError:
        raise
    except Exception as exc:  # Pillow raises many types for corrupt or unsupported data
        raise GltfError(where, f"is not a decodable PNG, JPEG or WebP image ({exc})") from None
    return np.ascontiguousarray(rgba)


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
