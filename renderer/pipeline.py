"""request -> render faces -> encode: the one function both the CLI and the workers call."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .cache_key import cache_key
from .render.face_render import render_levels
from .request import RenderRequest


@dataclass(frozen=True)
class RenderResult:
    data: bytes
    key: str
    media_type: str
    extension: str
    render_ms: float  # GL work and readback, every level
    encode_ms: float  # layout and container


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

        return encode_dds(levels, pixel=req.pixel, left_handed=True)
    from .encode.layouts import arrange, faces_zip
    from .encode.png_encode import encode_png

    if req.layout == "faces":
        return faces_zip(levels[0])
    return encode_png(arrange(levels[0], req.layout, req.seam))


def render_request(req: RenderRequest) -> RenderResult:
    """Render and encode a validated request."""
    t0 = time.perf_counter()
    if req.filter != "none" or req.format == "sh":  # filtered maps and SH: renderer/ibl
        from .ibl.probe import render_ibl

        out = render_ibl(req)
        t1 = time.perf_counter()
        data = out.document or encode_levels(req, out.levels, out.key_values)
    else:
        levels = render_levels(req)
        t1 = time.perf_counter()
        data = encode_levels(req, levels)
    t2 = time.perf_counter()
    return RenderResult(
        data=data,
        key=cache_key(req),
        media_type=req.media_type,
        extension=req.extension,
        render_ms=(t1 - t0) * 1e3,
        encode_ms=(t2 - t1) * 1e3,
    )
