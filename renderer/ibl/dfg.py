"""The split-sum BRDF table (DFG), computed on the CPU with numpy, as Filament's cmgen does.

Texel (i, j), row 0 first: NdotV = (i + 0.5) / S, roughness = (j + 0.5) / S, alpha =
roughness^2. R = A and G = B with specular = F0 * A + B: the GGX lobe with the
height-correlated Smith visibility of glTF-Sample-Viewer and Filament, importance-sampled.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .samples import hammersley

DFG_SAMPLES = 4096  # worst error against quadrature 0.007 with 1024, 0.002 with 4096
# Near grazing the estimate's variance is highest: against quadrature the worst error there
# is 0.009 with 1024 samples and 0.0013 with 16384; those columns get GRAZING_SAMPLES.
GRAZING_NDOTV = 0.125
GRAZING_SAMPLES = 16384


def smith_ggx_correlated(
    n_dot_v: np.ndarray, n_dot_l: np.ndarray, a2: float | np.ndarray
) -> np.ndarray:
    """Visibility V = G / (4 n.l n.v), height-correlated (Heitz 2014)."""
    gv = n_dot_l * np.sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2)
    gl = n_dot_v * np.sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2)
    return 0.5 / np.maximum(gv + gl, 1e-30)


def _dfg_row(roughness: float, n_dot_v: np.ndarray, count: int) -> np.ndarray:
    """(len(n_dot_v), 2) A and B for one roughness."""
    alpha = roughness * roughness
    a2 = alpha * alpha
    u, v = hammersley(count).T
    cos_h = np.sqrt((1.0 - u) / (1.0 + (a2 - 1.0) * u))[None, :]
    sin_h = np.sqrt(np.maximum(0.0, 1.0 - cos_h * cos_h))
    cos_phi = np.cos(2.0 * math.pi * v)[None, :]
    nv = n_dot_v[:, None]
    # v = (sqrt(1 - nv^2), 0, nv); h = (sin_h cos_phi, sin_h sin_phi, cos_h).
    v_dot_h = np.sqrt(1.0 - nv * nv) * sin_h * cos_phi + nv * cos_h
    n_dot_l = 2.0 * v_dot_h * cos_h - nv
    ok = (n_dot_l > 0.0) & (v_dot_h > 0.0)
    nl = np.where(ok, n_dot_l, 0.0)
    vh = np.maximum(v_dot_h, 0.0)
    # f / pdf with pdf_l = D (n.h) / (4 v.h) and f = D V (n.l): 4 V (n.l) (v.h) / (n.h).
    g = np.where(ok, 4.0 * smith_ggx_correlated(nv, nl, a2) * nl * vh / cos_h, 0.0)
    fc = (1.0 - vh) ** 5
    return np.stack([((1.0 - fc) * g).mean(axis=1), (fc * g).mean(axis=1)], axis=-1)


@lru_cache(maxsize=4)
def dfg_lut(size: int, count: int = DFG_SAMPLES) -> np.ndarray:
    """(size, size, 2) float32 table, [row j = roughness, column i = NdotV]."""
    x = (np.arange(size) + 0.5) / size
    grazing = x < GRAZING_NDOTV
    rows = []
    for r in x:
        row = np.empty((size, 2))
        row[grazing] = _dfg_row(float(r), x[grazing], max(count, GRAZING_SAMPLES))
        row[~grazing] = _dfg_row(float(r), x[~grazing], count)
        rows.append(row)
    out = np.stack(rows).astype(np.float32)
    out.setflags(write=False)
    return out
