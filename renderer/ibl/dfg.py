"""The split-sum BRDF table (DFG), computed on the CPU with numpy, as Filament's cmgen does.

Texel (i, j), row 0 first: NdotV = (i + 0.5) / S, roughness = (j + 0.5) / S, alpha =
roughness^2. R = A and G = B with specular = F0 * A + B: the GGX lobe with the
height-correlated Smith visibility of glTF-Sample-Viewer and Filament, importance-sampled
through the visible normals.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .samples import hammersley

DFG_SAMPLES = 1024  # worst error against quadrature 0.0009 (0.0028 with 512)


def smith_ggx_correlated(
    n_dot_v: np.ndarray, n_dot_l: np.ndarray, a2: float | np.ndarray
) -> np.ndarray:
    """Visibility V = G / (4 n.l n.v), height-correlated (Heitz 2014)."""
    gv = n_dot_l * np.sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2)
    gl = n_dot_v * np.sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2)
    return 0.5 / np.maximum(gv + gl, 1e-30)


def _dfg_row(roughness: float, n_dot_v: np.ndarray, count: int) -> np.ndarray:
    """(len(n_dot_v), 2) A and B for one roughness.

    Half vectors are drawn from the distribution of visible normals (Heitz 2018), so each
    sample's weight f * n.l / pdf is G2(v, l) / G1(v), between 0 and 1: far less variance
    than sampling D alone, whose weights blow up near grazing (error 0.009 there with 1024
    samples, against 0.002 here with 512). Written out because no maintained package
    offers the table."""
    alpha = max(roughness * roughness, 1e-4)
    a2 = alpha * alpha
    # float32 halves the time; the table is stored as 16-bit anyway.
    u1, u2 = (hammersley(count).T.astype(np.float32))[:, None, :]  # (1, count) each
    nv = n_dot_v.astype(np.float32)[:, None]
    vx, vz = np.sqrt(1.0 - nv * nv), nv  # v = (vx, 0, vz)
    # Stretch the view into the hemisphere configuration, sample the projected area.
    sx, sz = alpha * vx, vz
    norm = np.sqrt(sx * sx + sz * sz)
    hx, hz = sx / norm, sz / norm  # Vh = (hx, 0, hz); T1 = (0, 1, 0), T2 = Vh x T1
    r, phi = np.sqrt(u1), np.float32(2.0 * math.pi) * u2
    t1, t2 = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1.0 + hz)
    t2 = (1.0 - s) * np.sqrt(np.maximum(0.0, 1.0 - t1 * t1)) + s * t2
    tz = np.sqrt(np.maximum(0.0, 1.0 - t1 * t1 - t2 * t2))
    # Nh = t1 * T1 + t2 * T2 + tz * Vh, with T2 = (-hz, 0, hx).
    nx, nz = -t2 * hz + tz * hx, t2 * hx + tz * hz  # ny = t1
    mx, my, mz = alpha * nx, alpha * t1, np.maximum(nz, 0.0)
    mlen = np.sqrt(mx * mx + my * my + mz * mz)
    mx, mz = mx / mlen, mz / mlen
    v_dot_h = np.clip(vx * mx + vz * mz, 0.0, 1.0)
    n_dot_l = 2.0 * v_dot_h * mz - nv
    ok = n_dot_l > 0.0
    nl = np.where(ok, n_dot_l, 0.0)
    g2 = 4.0 * smith_ggx_correlated(nv, nl, a2) * nl * nv
    g1 = 2.0 * nv / (nv + np.sqrt(a2 + (1.0 - a2) * nv * nv))
    w = np.where(ok, g2 / g1, 0.0)
    fc = (1.0 - v_dot_h) ** 5
    return np.stack([((1.0 - fc) * w).mean(axis=1), (fc * w).mean(axis=1)], axis=-1)


@lru_cache(maxsize=8)
def dfg_lut(size: int, count: int = DFG_SAMPLES) -> np.ndarray:
    """(size, size, 2) float32 table, [row j = roughness, column i = NdotV]."""
    x = (np.arange(size) + 0.5) / size
    out = np.stack([_dfg_row(float(r), x, count) for r in x]).astype(np.float32)
    out.setflags(write=False)
    return out
