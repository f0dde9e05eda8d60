"""The probe pipeline's use of this package: render the radiance the filters need, run them,
and hand back finished levels (or the SH document) for the encoders."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..conventions import CONVENTIONS_VERSION, level_sizes
from ..encode.srgb import linear_to_srgb8
from ..render.face_render import CubeRenderer, get_renderer
from ..request import RenderRequest
from .cube import RadianceCube
from .prefilter import (
    GGX_SAMPLES,
    LAMBERTIAN_SAMPLES,
    ggx_sample_counts,
    irradiance,
    level_roughness,
    prefilter_ggx,
)
from .samples import LOD_BIAS
from .sh import sh9

FILTER_KEY = "cubeprobe.filter"
# Smallest radiance cube a filter samples: a small irradiance map still integrates a
# well-resolved sky.
MIN_SOURCE_SIZE = 64
SH_ORDER = ("Y00", "Y1-1", "Y10", "Y11", "Y2-2", "Y2-1", "Y20", "Y21", "Y22")


@dataclass(frozen=True)
class IblOutput:
    levels: list[np.ndarray] = field(default_factory=list)  # in the request's pixel format
    key_values: dict[str, str] = field(default_factory=dict)  # extra KTX2 key/value data
    document: bytes | None = None  # format "sh"


def source_size(size: int) -> int:
    """The request size rounded up to a power of two (exact 2x2 box mips), at least 64."""
    return max(MIN_SOURCE_SIZE, 1 << max(0, size - 1).bit_length())


def radiance_faces(
    renderer: CubeRenderer, req: RenderRequest, size: int, gltf: Any = None
) -> np.ndarray:
    """Linear (6, size, size, 4) float16 radiance with 90-degree faces (seam "none")."""
    src = req.model_copy(
        update={
            "size": size,
            "seam": "none",
            "format": "ktx2",
            "layout": "cross-horizontal",
            "pixel": "rgba16f",
            "mipmaps": False,
            "supercompression": "none",
            "filter": "none",
        }
    )
    return renderer.render(src, gltf=gltf)[0]


def _encode(level: np.ndarray, pixel: str) -> np.ndarray:
    if pixel == "rgba16f":
        out = level.astype(np.float16)
        out[..., 3] = 1.0
        return out
    out8 = linear_to_srgb8(level)
    out8[..., 3] = 255
    return out8


def _ggx(renderer: CubeRenderer, req: RenderRequest, gltf: Any) -> IblOutput:
    # Level 0 is the radiance itself, rendered exactly as an unfiltered probe would be. When
    # it is a linear power-of-two cube it is also the source the filter samples (a fov one
    # through its lookup correction): one render instead of two. An rgba8 level 0 is sRGB8
    # (no HDR), another size needs a power-of-two source: those render it on its own.
    n_src = source_size(req.size)
    plain = req.model_copy(update={"filter": "none", "mipmaps": False})
    level0 = renderer.render(plain, gltf=gltf)[0]
    own = n_src == req.size and req.pixel == "rgba16f"
    if own:
        cube = RadianceCube(renderer.ctx, level0, req.seam)
    else:
        cube = RadianceCube(renderer.ctx, radiance_faces(renderer, req, n_src, gltf))
    try:
        rest = prefilter_ggx(cube, req.size, req.seam, GGX_SAMPLES)
    finally:
        cube.release()
    sizes = level_sizes(req.size, True)
    info = {
        "filter": "ggx",
        "mapping": "roughness = level / (levelCount - 1); alpha = roughness^2",
        "prefilter": "split sum, n = v = r, GGX D weighted by n.l (Karis 2013)",
        "method": "GPU importance sampling, filtered (Krivanek & Colbert 2008)",
        "lodBias": LOD_BIAS,
        "sourceSize": n_src,
        "sourceSeam": req.seam if own else "none",
        "levels": [
            {"level": i, "size": n, "roughness": r, "samples": c}
            for i, (n, r, c) in enumerate(
                zip(sizes, level_roughness(len(sizes)), ggx_sample_counts(len(sizes)), strict=True)
            )
        ],
    }
    levels = [level0, *(_encode(level, req.pixel) for level in rest)]
    return IblOutput(levels=levels, key_values={FILTER_KEY: _compact(info)})


def _lambertian(renderer: CubeRenderer, req: RenderRequest, gltf: Any) -> IblOutput:
    n_src = source_size(req.size)
    cube = RadianceCube(renderer.ctx, radiance_faces(renderer, req, n_src, gltf))
    try:
        sizes = level_sizes(req.size, req.mipmaps)
        levels = [
            _encode(irradiance(cube, n, req.seam, LAMBERTIAN_SAMPLES), req.pixel) for n in sizes
        ]
    finally:
        cube.release()
    info = {
        "filter": "lambertian",
        "definition": "(1/pi) * integral of L(w) max(0, n.w) dw",
        "method": "GPU cosine importance sampling, filtered (Krivanek & Colbert 2008)",
        "lodBias": LOD_BIAS,
        "samples": LAMBERTIAN_SAMPLES,
        "sourceSize": n_src,
    }
    return IblOutput(levels=levels, key_values={FILTER_KEY: _compact(info)})


def sh_document(coefficients: np.ndarray, req: RenderRequest) -> dict:
    return {
        "coefficients": [[float(c) for c in row] for row in coefficients],
        "basis": "three.js SphericalHarmonics3",
        "order": list(SH_ORDER),
        "quantity": "radiance: coefficient i = integral of L(w) Y_i(w) dw",
        "space": "world, +Y up",
        "position": list(req.position),
        "sourceSize": req.size,
        "conventions": CONVENTIONS_VERSION,
    }


def _sh(renderer: CubeRenderer, req: RenderRequest, gltf: Any) -> IblOutput:
    faces = radiance_faces(renderer, req, req.size, gltf)
    doc = sh_document(sh9(faces), req)
    return IblOutput(document=(json.dumps(doc, indent=1, sort_keys=True) + "\n").encode())


def _compact(value: object) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def render_ibl(
    req: RenderRequest, renderer: CubeRenderer | None = None, gltf: Any = None
) -> IblOutput:
    """A validated request with a filter or format "sh"; `gltf` is the uploaded scene
    (renderer/render/gltf_scene.GpuScene) of a request with `scene.gltf`."""
    renderer = renderer or get_renderer()
    if req.format == "sh":
        return _sh(renderer, req, gltf)
    if req.filter == "ggx":
        return _ggx(renderer, req, gltf)
    if req.filter == "lambertian":
        return _lambertian(renderer, req, gltf)
    raise ValueError(f"nothing to filter: {req.filter!r}")
