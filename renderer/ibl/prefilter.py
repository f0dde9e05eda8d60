"""The two filters over a whole chain: which roughness and sample table each level gets."""

from __future__ import annotations

import moderngl
import numpy as np

from ..conventions import SeamMode, level_sizes
from ..render.seams import average_edges
from .cube import RadianceCube
from .roughness_filter import CubeFilter
from .samples import cosine_table, ggx_table

# Chosen with bench/ibl_bench.py (error against quadrature as a function of the count).
# GGX: per level 1, 2, 3, 4 and beyond. Error falls about as 1/count; the big first levels
# (narrow lobes) are most of the cost, the wide lobes need many samples on few texels.
GGX_SAMPLES: tuple[int, ...] = (64, 128, 256, 512)
LAMBERTIAN_SAMPLES = 256

_filters: dict[int, CubeFilter] = {}


def _filter(ctx: moderngl.Context) -> CubeFilter:
    # One per context; a worker process has exactly one.
    key = id(ctx)
    if key not in _filters:
        _filters[key] = CubeFilter(ctx)
    return _filters[key]


def level_roughness(levels: int) -> list[float]:
    """glTF-Sample-Viewer's mapping lod = roughness * (levels - 1)."""
    if levels == 1:
        return [0.0]
    return [level / (levels - 1) for level in range(levels)]


def _seam_free(level: np.ndarray, seam: SeamMode) -> np.ndarray:
    # Twin edge texels already get identical values (same direction bits); the mean makes
    # that a guarantee, and is what makes a fov 1x1 level the mean of its six faces.
    return average_edges(level) if seam == "fov" else level


def ggx_sample_counts(levels: int, samples: tuple[int, ...] = GGX_SAMPLES) -> list[int]:
    """Samples per level (0 for level 0, the radiance itself); the last entry repeats."""
    return [0] + [samples[min(i, len(samples) - 1)] for i in range(levels - 1)]


def prefilter_ggx(
    cube: RadianceCube, size: int, seam: SeamMode, samples: tuple[int, ...] = GGX_SAMPLES
) -> list[np.ndarray]:
    """Levels 1.. of the GGX chain of face edge `size`: level L has roughness L/(levels-1).
    Level 0 (roughness 0, the radiance itself) is the caller's."""
    sizes = level_sizes(size, True)
    counts = ggx_sample_counts(len(sizes), samples)
    flt = _filter(cube.texture.ctx)
    out = []
    for level in range(1, len(sizes)):
        n, roughness = sizes[level], level_roughness(len(sizes))[level]
        table = ggx_table(roughness, counts[level], cube.size)
        out.append(_seam_free(flt.level(cube, table, n, seam), seam))
    return out


def irradiance(
    cube: RadianceCube, size: int, seam: SeamMode, samples: int = LAMBERTIAN_SAMPLES
) -> np.ndarray:
    """(1/pi) * integral of L(w) max(0, n.w) dw at every texel of a (6, size, size, 4) level."""
    table = cosine_table(samples, cube.size)
    return _seam_free(_filter(cube.texture.ctx).level(cube, table, size, seam), seam)
