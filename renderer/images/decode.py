"""Pixels of a probed image as linear float32 RGB (H, W, 3), with maintained readers:
OpenCV for Radiance .hdr and PNG, the OpenEXR package for OpenEXR (the OpenCV wheels are
built without it).

Transfer: .hdr and .exr hold linear radiance. PNG samples (8- or 16-bit) are sRGB-encoded,
as PNG's own default and as every PNG cubeprobe writes, so our PNG output read back gives
the linear values it was encoded from. Alpha is dropped; grey is used for R, G and B.
Negative values become 0 and values above MAX_VALUE are clamped to it (a radiance bound, so
that exposure * intensity * value stays finite in float32); NaN and Inf are refused.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from ..encode.srgb import SRGB8_TO_LINEAR, srgb_to_linear
from .header import ImageError, ImageHeader

MAX_VALUE = 1e6  # the renderer's MAX_RADIANCE


def decode_pixels(data: bytes, header: ImageHeader) -> np.ndarray:
    """Linear float32 (height, width, 3); ImageError when the pixels cannot be read."""
    if header.format == "exr":
        rgb = _exr(data)
    else:
        rgb = _opencv(data, header)
    if rgb.shape[:2] != (header.height, header.width):
        raise ImageError(
            f"the pixels are {rgb.shape[1]}x{rgb.shape[0]}, the header said "
            f"{header.width}x{header.height}"
        )
    bad = int(np.count_nonzero(~np.isfinite(rgb)))
    if bad:
        raise ImageError(f"{bad} samples are NaN or infinite")
    return np.clip(rgb, 0.0, MAX_VALUE, out=rgb)


def _opencv(data: bytes, header: ImageHeader) -> np.ndarray:
    import cv2

    _quiet(cv2)
    decoded = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if decoded is None:
        raise ImageError(f"the {header.format.upper()} pixel data cannot be decoded (truncated?)")
    img: np.ndarray = np.asarray(decoded)
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[2] in (1, 2):  # grey, grey + alpha
        bgr = np.repeat(img[..., :1], 3, axis=2)
    else:
        bgr = img[..., :3]
    rgb = bgr[..., ::-1]
    if img.dtype == np.uint8:
        return SRGB8_TO_LINEAR[rgb].astype(np.float32)
    if img.dtype == np.uint16:
        return srgb_to_linear(rgb / 65535.0).astype(np.float32)
    return np.ascontiguousarray(rgb, dtype=np.float32)


def _quiet(cv2: Any) -> None:
    """OpenCV logs decode failures to stderr; the ImageError says it, once, as JSON."""
    logging = getattr(getattr(cv2, "utils", None), "logging", None)
    if logging is not None:  # builds without the logging API print nothing to silence
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)


def _exr(data: bytes) -> np.ndarray:
    import OpenEXR

    try:
        with OpenEXR.File(io.BytesIO(data), separate_channels=True) as f:
            # Copied inside the block: the arrays belong to the file object.
            channels = {name: np.array(ch.pixels) for name, ch in f.channels().items()}
    except Exception as exc:
        raise ImageError(f"the OpenEXR pixel data cannot be decoded: {exc}") from None
    names = ("R", "G", "B") if all(c in channels for c in "RGB") else ("Y", "Y", "Y")
    if names[0] not in channels:
        raise ImageError(f"OpenEXR channels {sorted(channels)}: need R, G and B (or Y)")
    return np.stack([channels[c].astype(np.float32) for c in names], axis=-1)
