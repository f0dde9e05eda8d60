"""The sheen layer's directional albedo E(cos, sheen roughness), for KHR_materials_sheen's
albedo scaling: the Charlie distribution and visibility (Conty and Kulla 2017, the
extension's formulas) integrated over the hemisphere by midpoint quadrature. Written out:
no maintained package ships the table (the spec points at Filament's cmgen, a C++ tool).

Texel (i, j): cos = (i + 0.5) / S, roughness = (j + 0.5) / S, alpha = max(roughness, 0.07)^2
(the Sample Viewer's and three.js's alpha = roughness^2, three.js's floor of 0.07).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

SHEEN_SIZE = 32
SHEEN_MIN_ROUGHNESS = 0.07


def charlie_d(n_dot_h: np.ndarray, alpha: float) -> np.ndarray:
    inv = 1.0 / alpha
    sin2 = np.maximum(1.0 - n_dot_h * n_dot_h, 0.0)
    return (2.0 + inv) * sin2 ** (0.5 * inv) / (2.0 * math.pi)


def _l(x: np.ndarray, alpha: float) -> np.ndarray:
    t = (1.0 - alpha) ** 2
    a = 21.5473 + t * (25.3245 - 21.5473)
    b = 3.82987 + t * (3.32435 - 3.82987)
    c = 0.19823 + t * (0.16801 - 0.19823)
    d = -1.97760 + t * (-1.27393 + 1.97760)
    e = -4.32054 + t * (-4.85967 + 4.32054)
    return a / (1.0 + b * np.power(x, c)) + d * x + e


def charlie_lambda(cos: np.ndarray, alpha: float) -> np.ndarray:
    c = np.abs(cos)
    lo = np.exp(_l(np.minimum(c, 0.5), alpha))
    hi = np.exp(2.0 * _l(np.array(0.5), alpha) - _l(np.maximum(1.0 - c, 0.0), alpha))
    return np.where(c < 0.5, lo, hi)


def sheen_albedo(n_dot_v: np.ndarray, roughness: float, steps: int = 64) -> np.ndarray:
    """E at each n.v: the white sheen BRDF times n.l, integrated over the hemisphere of l."""
    alpha = max(roughness, SHEEN_MIN_ROUGHNESS) ** 2
    theta = (np.arange(steps) + 0.5) * (0.5 * math.pi / steps)
    phi = (np.arange(2 * steps) + 0.5) * (math.pi / steps)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    lx, ly, lz = np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)
    vz = np.asarray(n_dot_v, np.float64).reshape(-1, 1, 1)
    vx = np.sqrt(np.maximum(1.0 - vz * vz, 0.0))
    hx, hz = lx + vx, lz + vz
    n_dot_h = hz / np.sqrt(hx * hx + ly * ly + hz * hz)
    vis = 1.0 / ((1.0 + charlie_lambda(vz, alpha) + charlie_lambda(lz, alpha)) * (4.0 * vz * lz))
    d_omega = np.sin(t) * (0.5 * math.pi / steps) * (math.pi / steps)
    return np.sum(charlie_d(n_dot_h, alpha) * vis * lz * d_omega, axis=(1, 2))


@lru_cache(maxsize=2)
def sheen_lut(size: int = SHEEN_SIZE) -> np.ndarray:
    """(size, size) float32, [row j = roughness, column i = cos]."""
    x = (np.arange(size) + 0.5) / size
    out = np.stack([sheen_albedo(x, float(r)) for r in x]).astype(np.float32)
    out.setflags(write=False)
    return out
