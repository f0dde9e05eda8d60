"""The KHR_materials ior, specular, clearcoat and sheen BRDF in numpy, written from the
extensions' specs (and the core's Appendix B), independently of the shader: for the
analytic plane tests in test_render_layers.py."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

DFG_EDGE = (0.5 / 64, 63.5 / 64)  # the service's DFG table is read at texel centres


@dataclass(frozen=True)
class Mat:
    base: tuple[float, float, float] = (0.8, 0.8, 0.8)
    metallic: float = 0.0
    roughness: float = 0.5
    ior: float = 1.5
    specular: float = 1.0
    specular_color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    clearcoat: float = 0.0
    clearcoat_roughness: float = 0.0
    sheen_color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sheen_roughness: float = 0.0


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1, keepdims=True)


def ggx(nl: np.ndarray, nv: np.ndarray, nh: np.ndarray, rough: float) -> np.ndarray:
    """D * Vis (height-correlated Smith), alpha = roughness^2."""
    a2 = max(rough * rough, 1e-3) ** 2
    d = a2 / (math.pi * (nh * nh * (a2 - 1) + 1) ** 2)
    vis = 0.5 / (nl * np.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nl * nl * (1 - a2) + a2))
    return d * vis


def _hemisphere(m: int = 96) -> tuple[np.ndarray, np.ndarray, float]:
    """Midpoint grid over l: (cos theta uniform, phi), n.l, and the solid angle per point
    divided by n.l (d(cos) d(phi))."""
    ct = (np.arange(m) + 0.5) / m
    ph = (np.arange(2 * m) + 0.5) * math.pi / m
    c, p = np.meshgrid(ct, ph, indexing="ij")
    st = np.sqrt(1 - c * c)
    return np.stack([st * np.cos(p), st * np.sin(p), c], -1), c, (1 / m) * (math.pi / m)


def _albedo(cosv: np.ndarray, brdf: Any, rough: float) -> tuple[np.ndarray, np.ndarray]:
    """A white lobe's directional albedo at each n.v in `cosv`, by hemisphere quadrature."""
    dirs, c, dw = _hemisphere()
    out = []
    for cv in cosv:
        v = np.array([math.sqrt(1 - cv * cv), 0.0, cv])
        h = (dirs + v) / np.linalg.norm(dirs + v, axis=-1, keepdims=True)
        out.append(float(np.sum(brdf(c, np.array(cv), h[..., 2], rough) * c) * dw))
    return cosv, np.array(out)


@lru_cache(maxsize=8)
def _ess_grid(rough: float) -> tuple[np.ndarray, np.ndarray]:
    """Ess(n.v) = A + B: the GGX lobe's directional albedo at F0 = 1 (the energy
    compensation's), by quadrature at the service's DFG texel centres in n.v."""
    return _albedo((np.arange(32) + 0.5) / 32, ggx, rough)


def split_sum(cos: float, rough: float) -> tuple[float, float]:
    """(A, B) of the split sum at n.v = cos: F0 * A + B is the lobe's albedo with Schlick."""
    dirs, c, dw = _hemisphere()
    v = np.array([math.sqrt(1 - cos * cos), 0.0, cos])
    h = (dirs + v) / np.linalg.norm(dirs + v, axis=-1, keepdims=True)
    w = ggx(c, np.array(cos), h[..., 2], rough) * c * dw
    fc = (1 - np.clip(np.sum(h * v, axis=-1), 0, 1)) ** 5
    return float(np.sum(w * (1 - fc))), float(np.sum(w * fc))


def ess(cos: np.ndarray, rough: float) -> np.ndarray:
    grid, e = _ess_grid(rough)
    return np.asarray(np.interp(cos, grid, e))


def _charlie_l(x: np.ndarray, a: float) -> np.ndarray:
    t = (1 - a) ** 2
    lerp = lambda p, q: p + (q - p) * t  # noqa: E731
    return (
        lerp(21.5473, 25.3245) / (1 + lerp(3.82987, 3.32435) * x ** lerp(0.19823, 0.16801))
        + lerp(-1.97760, -1.27393) * x
        + lerp(-4.32054, -4.85967)
    )


def _lambda(c: np.ndarray, a: float) -> np.ndarray:
    c = np.abs(c)
    return np.where(
        c < 0.5,
        np.exp(_charlie_l(np.minimum(c, 0.5), a)),
        np.exp(2 * _charlie_l(np.array(0.5), a) - _charlie_l(np.maximum(1 - c, 0), a)),
    )


def sheen_brdf(nl: np.ndarray, nv: np.ndarray, nh: np.ndarray, rough: float) -> np.ndarray:
    """Charlie D * V (alpha = max(roughness, 0.07)^2, as the Sample Viewer and three.js)."""
    a = max(rough, 0.07) ** 2
    d = (2 + 1 / a) * np.maximum(1 - nh * nh, 0) ** (0.5 / a) / (2 * math.pi)
    vis = 1 / ((1 + _lambda(nv, a) + _lambda(nl, a)) * 4 * nv * nl)
    return d * vis


@lru_cache(maxsize=8)
def _sheen_e_grid(rough: float) -> tuple[np.ndarray, np.ndarray]:
    """E(n.v) of the white sheen lobe, the albedo scaling's, by the same quadrature."""
    return _albedo(np.linspace(0.02, 1.0, 33), sheen_brdf, rough)


def sheen_e(cos: np.ndarray, rough: float) -> np.ndarray:
    grid, e = _sheen_e_grid(rough)
    return np.asarray(np.interp(cos, grid, e))


def radiance(
    n: np.ndarray, v: np.ndarray, to_l: np.ndarray, m: Mat, compensate: bool = True
) -> np.ndarray:
    """f * n.l (..., 3) for a white light of irradiance 1 at normal incidence."""
    h = (v + to_l) / np.linalg.norm(v + to_l, axis=-1, keepdims=True)
    nl, nv, nh, vh = (np.clip(_dot(*p), 0, 1) for p in ((n, to_l), (n, v), (n, h), (v, h)))
    nv = np.maximum(nv, 1e-4)
    base = np.asarray(m.base)
    schlick = (1 - vh) ** 5
    spec = ggx(nl, nv, nh, m.roughness)
    k = 1 / ess(np.clip(nv, *DFG_EDGE), float(np.clip(m.roughness, *DFG_EDGE))) - 1
    k = k if compensate else 0 * k
    # KHR_materials_ior / _specular: fresnel_mix with F0 = min(((ior-1)/(ior+1))^2 *
    # specularColor, 1), weight = specular.
    f0 = np.minimum(((m.ior - 1) / (m.ior + 1)) ** 2 * np.asarray(m.specular_color), 1.0)
    fr = f0 + (1 - f0) * schlick
    dielectric = (1 - m.specular * fr.max(axis=-1, keepdims=True)) * base / math.pi
    dielectric = dielectric + m.specular * fr * spec * (1 + f0 * k)
    metal = spec * (1 + base * k) * (base + (1 - base) * schlick)
    f = ((1 - m.metallic) * dielectric + m.metallic * metal) * nl
    if max(m.sheen_color) > 0:  # albedo scaling (KHR_materials_sheen)
        sc = np.asarray(m.sheen_color)
        smax = max(m.sheen_color)
        scale = np.minimum(
            1 - smax * sheen_e(nv, m.sheen_roughness), 1 - smax * sheen_e(nl, m.sheen_roughness)
        )
        lit = nl > 1e-4
        sheen = np.where(lit, sc * sheen_brdf(np.maximum(nl, 1e-4), nv, nh, m.sheen_roughness), 0)
        f = f * np.maximum(scale, 0) + sheen * nl
    if m.clearcoat > 0:  # fresnel_coat, F(0.04) at the coat normal's n.v
        fc = m.clearcoat * (0.04 + 0.96 * (1 - nv) ** 5)
        f = f * (1 - fc) + fc * ggx(nl, nv, nh, m.clearcoat_roughness) * nl
    return f
