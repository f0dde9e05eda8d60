"""Output-size guard: refuse, before rendering, a request whose result would be too big."""

from __future__ import annotations

from renderer.conventions import level_sizes
from renderer.request import RenderRequest

# Pixels of the delivered image per face texel, by PNG layout (crosses leave half empty).
_LAYOUT_AREA = {
    "cross-horizontal": 12,
    "cross-vertical": 12,
    "strip-horizontal": 6,
    "strip-vertical": 6,
    "equirect": 2,
    "faces": 6,
}
SH_DOCUMENT_BYTES = 2048  # format "sh": 27 numbers and a few labels


class OutputTooLarge(Exception):
    def __init__(self, estimate: int, limit: int) -> None:
        super().__init__(
            f"size: the output would be about {estimate >> 20} MiB uncompressed, "
            f"above the limit of {limit >> 20} MiB; ask for a smaller size"
        )


def estimated_output_bytes(req: RenderRequest) -> int:
    """Uncompressed bytes of the result: what a decoder must hold, and about what the worker
    holds while encoding. Compressed files are smaller except for noise-like images, where
    PNG or zstd add a fraction of a percent of framing."""
    # bc6h/bc7: the worker holds the rgba16f/rgba8 texels it compresses.
    bytes_per_texel = 8 if req.pixel in ("rgba16f", "bc6h") else 4
    if req.format == "sh":
        return SH_DOCUMENT_BYTES
    if req.format in ("ktx2", "dds"):
        chain = req.mipmaps or req.filter == "ggx"  # a ggx map is always the whole chain
        texels = 6 * sum(n * n for n in level_sizes(req.size, chain))
        return texels * bytes_per_texel
    return _LAYOUT_AREA[req.layout] * req.size * req.size * bytes_per_texel


def check_output_size(req: RenderRequest, limit: int) -> None:
    estimate = estimated_output_bytes(req)
    if estimate > limit:
        raise OutputTooLarge(estimate, limit)
