"""Importance-sample tables for the roughness and irradiance filters (numpy, on the CPU).

With n = v = r every sample's tangent-space direction, weight and source mip level depend
only on the lobe, not on the texel, so one table per level serves every texel (as in
Filament's cmgen). Each row is (l.x, l.y, l.z, lod) in the frame (t, b, n), plus a weight.

Filtered importance sampling (Krivanek & Colbert 2008, GPU Gems 3 ch. 20): a sample of
density pdf stands for the solid angle 1 / (count * pdf); it reads the source mip whose
texels cover that much, lod = 0.5 * log2(omega_s / omega_texel) + bias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# GPU Gems 3 adds one level to hide the fixed sample pattern; that blur is a bias that grows
# with the footprint (a box-filtered linear sky shrinks toward its mean): against quadrature
# on the direction sky (N = 64, 16 to 256 samples) bias 1 tripled the worst error of bias 0
# at every count, and bias 0.5 doubled it, so no bias is added.
LOD_BIAS = 0.0


@dataclass(frozen=True)
class SampleTable:
    rows: np.ndarray  # (count, 4) float32: tangent-space direction, source lod
    weights: np.ndarray  # (count,) float32, summing to 1

    @property
    def count(self) -> int:
        return int(self.rows.shape[0])


def hammersley(count: int) -> np.ndarray:
    """(count, 2): (i / count, radical inverse base 2 of i)."""
    i = np.arange(count, dtype=np.int64)
    inverse = np.zeros(count)
    bits, scale = i.copy(), 0.5
    while bits.any():
        inverse += (bits & 1) * scale
        bits >>= 1
        scale *= 0.5
    return np.stack([i / count, inverse], axis=-1)


def ggx_d(n_dot_h: np.ndarray, alpha: float) -> np.ndarray:
    a2 = alpha * alpha
    d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0
    return a2 / (math.pi * d * d)


# A sample far out in a narrow lobe stands for a region over which the kernel falls
# steeply; a source texel wider than TAIL_CLAMP times the sample's angle from the lobe
# centre would carry a bright spot's energy out there. Measured on a 5.7-degree sun at
# roughness 1/6 (tests/ibl/test_filters.py): lobe width 1.37x the quadrature value without
# the clamp, 1.04x with it, the same energy.
TAIL_CLAMP = 1.0


def _lod(
    pdf: np.ndarray, count: int, source_size: int, angle: np.ndarray | None = None
) -> np.ndarray:
    omega_s = 1.0 / (count * np.maximum(pdf, 1e-30))
    omega_p = 4.0 * math.pi / (6.0 * source_size * source_size)
    lod = 0.5 * np.log2(omega_s / omega_p) + LOD_BIAS
    if angle is not None:
        cap = np.log2(np.maximum(TAIL_CLAMP * angle / math.sqrt(omega_p), 1e-9))
        lod = np.minimum(lod, np.maximum(cap, 0.0))
    return np.clip(lod, 0.0, math.log2(source_size))


def ggx_table(roughness: float, count: int, source_size: int) -> SampleTable:
    """Split-sum prefilter lobe: l = reflect(-n, h), h ~ D(h)(n.h), weight n.l (Karis 2013)."""
    alpha = max(roughness * roughness, 1e-4)
    u, v = hammersley(count).T
    cos_h = np.sqrt((1.0 - u) / (1.0 + (alpha * alpha - 1.0) * u))
    sin_h = np.sqrt(np.maximum(0.0, 1.0 - cos_h * cos_h))
    phi = 2.0 * math.pi * v
    h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=-1)
    l_dir = 2.0 * cos_h[:, None] * h - np.array([0.0, 0.0, 1.0])
    n_dot_l = l_dir[:, 2]
    keep = n_dot_l > 0.0
    # pdf of l with n = v: D(h) (n.h) / (4 v.h) = D(h) / 4.
    pdf = ggx_d(cos_h, alpha) / 4.0
    lod = _lod(pdf, count, source_size, np.arccos(np.clip(n_dot_l, -1.0, 1.0)))
    rows = np.concatenate([l_dir, lod[:, None]], axis=-1)[keep]
    weights = n_dot_l[keep]
    return SampleTable(rows.astype(np.float32), (weights / weights.sum()).astype(np.float32))


def cosine_table(count: int, source_size: int) -> SampleTable:
    """Irradiance / pi: l ~ cos(theta) / pi, so the estimate is the plain mean of L."""
    u, v = hammersley(count).T
    cos_t = np.sqrt(1.0 - u)
    sin_t = np.sqrt(u)
    phi = 2.0 * math.pi * v
    l_dir = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=-1)
    lod = _lod(cos_t / math.pi, count, source_size)
    rows = np.concatenate([l_dir, lod[:, None]], axis=-1)
    return SampleTable(rows.astype(np.float32), np.full(count, 1.0 / count, dtype=np.float32))
