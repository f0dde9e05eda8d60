"""Image-based lighting from a radiance cube (modelled on Filament's libibl).

A few plain functions, usable from the probe pipeline or from a render pass that holds a
radiance cube of its own (a sky light):

- `RadianceCube(ctx, faces)`: upload linear (6, N, N, 4) seam-"none" faces with mips.
- `prefilter_ggx(cube, size, seam)`: split-sum GGX levels 1.. of a chain of face edge `size`.
- `irradiance(cube, size, seam)`: (1/pi) * integral of L max(0, n.w) dw at every texel.
- `sh9(faces, seam)`: radiance projected on the real SH basis (three.js order), numpy.
- `dfg_lut(size)`: the split-sum BRDF table, numpy.
"""

from __future__ import annotations

from .cube import RadianceCube
from .dfg import dfg_lut
from .prefilter import (
    GGX_SAMPLES,
    LAMBERTIAN_SAMPLES,
    ggx_sample_counts,
    irradiance,
    level_roughness,
    prefilter_ggx,
)
from .sh import sh9

__all__ = [
    "GGX_SAMPLES",
    "LAMBERTIAN_SAMPLES",
    "RadianceCube",
    "dfg_lut",
    "ggx_sample_counts",
    "irradiance",
    "level_roughness",
    "prefilter_ggx",
    "sh9",
]
