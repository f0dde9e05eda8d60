"""Reference integrals for the IBL tests, in numpy, written from the definitions alone (no
import from renderer/ibl): deterministic quadrature, never importance sampling."""

from __future__ import annotations

import math

import numpy as np


def ggx_d(cos_h: np.ndarray, alpha: float) -> np.ndarray:
    a2 = alpha * alpha
    d = cos_h * cos_h * (a2 - 1.0) + 1.0
    return a2 / (math.pi * d * d)


def lobe(alpha: float, points: int = 40000) -> tuple[np.ndarray, np.ndarray]:
    """The split-sum prefilter kernel with n = v = r as a function of theta, the angle
    between l and r: (theta, weight per unit theta) with weight = D(h) (n.l) * 2 pi sin(theta),
    normalised to integrate to 1 over the hemisphere. h bisects n and l, so theta_h = theta/2.
    The grid is dense near 0, where a small alpha puts the whole lobe."""
    s = (np.arange(points) + 0.5) / points
    theta = 0.5 * math.pi * s**4
    dtheta = 0.5 * math.pi * 4 * s**3 / points
    w = ggx_d(np.cos(theta / 2), alpha) * np.cos(theta) * 2 * math.pi * np.sin(theta) * dtheta
    return theta, w / w.sum()


def k_linear(alpha: float) -> float:
    """Mean of cos(theta) under the lobe: a linear environment 0.5 + 0.5 d prefilters to
    0.5 + 0.5 k R (the lobe is symmetric about R)."""
    theta, w = lobe(alpha)
    return float((w * np.cos(theta)).sum())


def lobe_second_moment(alpha: float) -> float:
    """Mean of 1 - cos(theta) under the lobe: its width."""
    theta, w = lobe(alpha)
    return float((w * (1 - np.cos(theta))).sum())


def lobe_kernel(alpha: float, cos_gamma: np.ndarray) -> np.ndarray:
    """Kernel value per steradian at angle gamma from R (0 beyond the hemisphere)."""
    z = ggx_d(np.cos(np.arccos(np.clip(cos_gamma, -1, 1)) / 2), alpha) * np.maximum(cos_gamma, 0)
    theta, _ = lobe(alpha)
    s = (np.arange(theta.size) + 0.5) / theta.size
    dtheta = 0.5 * math.pi * 4 * s**3 / theta.size
    norm = ggx_d(np.cos(theta / 2), alpha) * np.cos(theta) * 2 * math.pi * np.sin(theta) * dtheta
    return z / norm.sum()


def irradiance_over_pi(radiance, normals: np.ndarray, points: int = 256) -> np.ndarray:
    """(1/pi) * integral of L(w) max(0, n.w) dw by a product midpoint rule on the sphere
    (theta, phi), for a callable L of unit directions (..., 3) -> (..., 3)."""
    t = (np.arange(points) + 0.5) / points * math.pi
    p = (np.arange(2 * points) + 0.5) / (2 * points) * 2 * math.pi
    tt, pp = np.meshgrid(t, p, indexing="ij")
    w = np.sin(tt) * (math.pi / points) * (math.pi / points)
    d = np.stack([np.sin(tt) * np.cos(pp), np.cos(tt), np.sin(tt) * np.sin(pp)], -1).reshape(-1, 3)
    lw = radiance(d) * w.reshape(-1, 1)
    cos = np.maximum(normals.reshape(-1, 3) @ d.T, 0.0)
    return (cos @ lw / math.pi).reshape(*normals.shape[:-1], 3)


def disc_prefiltered(
    dirs: np.ndarray, centre: np.ndarray, radius: float, alpha: float, points: int = 64
) -> np.ndarray:
    """The prefiltered value at unit directions R (..., 3) of a disc of unit radiance and
    angular radius `radius` around `centre`: integral over the disc of K(R.l) dl, by a
    polar midpoint rule on the disc (alpha = 0: the disc's indicator itself)."""
    e1 = np.cross(centre, [0.0, 1.0, 0.0] if abs(centre[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(centre, e1)
    rho = (np.arange(points) + 0.5) / points * radius
    phi = (np.arange(2 * points) + 0.5) / (2 * points) * 2 * math.pi
    rr, pp = np.meshgrid(rho, phi, indexing="ij")
    w = (np.sin(rr) * (radius / points) * (math.pi / points)).reshape(-1)
    l_dir = (
        np.cos(rr)[..., None] * centre
        + (np.sin(rr) * np.cos(pp))[..., None] * e1
        + (np.sin(rr) * np.sin(pp))[..., None] * e2
    ).reshape(-1, 3)
    flat = dirs.reshape(-1, 3)
    out = np.empty(len(flat))
    for start in range(0, len(flat), 512):
        cos = flat[start : start + 512] @ l_dir.T
        out[start : start + 512] = lobe_kernel(alpha, cos) @ w
    return out.reshape(dirs.shape[:-1])
