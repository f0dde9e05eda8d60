"""Validate an uploaded image in a child process (the scene uploads' SceneInspector pool): a
hostile file that exhausts memory or crashes a decoder (OpenCV, OpenEXR) kills a child, not
the service. The header is checked against the limits before any pixel is decoded."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from renderer.images import ImageError, ImageLimits

from ..scenes.inspect import SceneInspector


def inspect_image_file(path: str, limits: ImageLimits) -> tuple[str, Any, Any]:
    """In the child: ("ok", summary fields, None) or ("error", field, message)."""
    from renderer.images import read_environment

    try:
        env = read_environment(Path(path).read_bytes(), limits)
    except ImageError as exc:
        return "error", exc.field, exc.message
    except MemoryError:
        return "error", "body", "the image needs more memory to decode than is allowed"
    except Exception as exc:  # a reader bug a hostile file found: still the file's 422
        return "bug", "body", f"{type(exc).__name__}: {exc}"
    h = env.header
    return (
        "ok",
        {
            "format": h.format,
            "width": h.width,
            "height": h.height,
            "channels": h.channels,
            "bit_depth": h.bit_depth,
            "layout": env.layout,
            "face_size": None if env.layout == "equirect" else int(env.pixels.shape[1]),
            "transfer": "srgb" if h.format == "png" else "linear",
        },
        None,
    )


def warm_up_images() -> None:
    """In the child: import the readers now, so the first upload does not pay for it."""
    import cv2  # noqa: F401
    import OpenEXR  # noqa: F401

    import renderer.images  # noqa: F401


def _image_error(field: str, message: str) -> Exception:
    return ImageError(message, field)


def image_inspector(limits: ImageLimits, processes: int, timeout_s: float) -> SceneInspector:
    return SceneInspector(
        limits, processes, timeout_s, inspect_image_file, warm_up_images, _image_error
    )
