"""Mitsuba 3's `sunsky` emitter for a request's `sky` background, evaluated directly
(no sampling, so no noise): its radiance through texel centres, and the sun's irradiance.

Written from docs/request.md and docs/lighting.md, never from renderer/: the sun is at
`sun_elevation` degrees above the horizon and `sun_azimuth` degrees from -Z towards +X;
our +Y (up) is Mitsuba's local +Z, through the rotation (x, y, z) -> (x, -z, y). Mitsuba's
`sky_scale` and `sun_scale` are both the background's `intensity`.
"""

from __future__ import annotations

import math

import mitsuba as mi
import numpy as np

SUN_HALF_APERTURE = math.radians(0.5358 / 2)  # Mitsuba's default `sun_aperture`, halved


def sun_vector(bg: dict) -> np.ndarray:
    el, az = math.radians(bg.get("sun_elevation", 45.0)), math.radians(bg.get("sun_azimuth", 0.0))
    return np.array([math.cos(el) * math.sin(az), math.sin(el), -math.cos(el) * math.cos(az)])


def _to_mitsuba(d: np.ndarray) -> np.ndarray:
    return np.stack([d[..., 0], -d[..., 2], d[..., 1]], axis=-1)


def emitter(bg: dict, *, sky: bool = True, sun: bool = True) -> mi.Emitter:
    scale = float(bg.get("intensity", 1.0))
    return mi.load_dict(
        {
            "type": "sunsky",
            "sun_direction": mi.ScalarVector3f(*_to_mitsuba(sun_vector(bg)).tolist()),
            "turbidity": float(bg.get("turbidity", 3.0)),
            "albedo": {"type": "rgb", "value": list(map(float, bg.get("albedo", [0.3] * 3)))},
            "sky_scale": scale if sky else 0.0,
            "sun_scale": scale if sun else 0.0,
        }
    )


def radiance(em: mi.Emitter, dirs: np.ndarray) -> np.ndarray:
    """(..., 3) radiance `em` sends back along unit `dirs` (ours, y up), one eval each."""
    flat = _to_mitsuba(dirs.reshape(-1, 3))
    out = np.empty_like(flat)
    si = mi.SurfaceInteraction3f()
    for k, d in enumerate(flat):
        si.wi = mi.Vector3f(*(-d).tolist())
        out[k] = np.array(em.eval(si))
    return out.reshape(dirs.shape)


def sun_irradiance(bg: dict, n: int = 16) -> np.ndarray:
    """RGB irradiance of Mitsuba's sun alone (sky_scale 0) on a plane facing it:
    Gauss-Legendre over the disc's cone (cos of the angle, and azimuth)."""
    em = emitter(bg, sky=False)
    s = sun_vector(bg)
    t1 = np.cross([0.0, 1.0, 0.0], s)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(s, t1)
    x, w = np.polynomial.legendre.leggauss(n)
    cos_cut = math.cos(SUN_HALF_APERTURE * 0.9999)  # stay inside the disc's edge
    ct = 0.5 * ((1 - cos_cut) * x + (1 + cos_cut))
    phi = math.pi * (x + 1)
    c, p = np.meshgrid(ct, phi, indexing="ij")
    st = np.sqrt(1 - c * c)
    dirs = c[..., None] * s + st[..., None] * (
        np.cos(p)[..., None] * t1 + np.sin(p)[..., None] * t2
    )
    rad = radiance(em, dirs)
    weight = np.outer(w, w) * c * (0.5 * (1 - cos_cut) * math.pi)
    return (rad * weight[..., None]).sum(axis=(0, 1))
