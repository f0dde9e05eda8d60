"""The Hosek-Wilkie 2012 analytic sky (RGB) and the sun, set up in numpy: the sky's nine
parameters per channel for one sun (evaluated per direction by the sky shader,
renderer/render/shaders.py) and the sun's irradiance.

Written from the papers (Hosek & Wilkie 2012, "An Analytic Model for Full Spectral Sky-Dome
Radiance"; 2013, "Adding a Solar-Radiance Function to the Hosek-Wilkie Skylight Model");
the coefficients are the authors' published data (hosek_rgb.npz, see README.md here).
No maintained Python package ships the model. Radiance comes in the units of Mitsuba 3's
`sunsky` (RGB mode), so the two can be compared directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

DATA = Path(__file__).with_name("hosek_rgb.npz")
SUN_HALF_APERTURE = math.radians(0.5358 / 2)  # the sun's mean angular radius
SUN_SOLID_ANGLE = 2 * math.pi * (1 - math.cos(SUN_HALF_APERTURE))
# The datasets' units to Mitsuba's: 1/(integral of CIE y-bar) for both, and for the sun
# the spectral-to-RGB factor of Mitsuba's RGB sun (its sunsky.h, SPEC_TO_RGB_SUN_CONV).
CIE_Y_NORMALIZATION = 1.0 / 106.7502593994140625
SUN_RGB_SCALE = 467.069280386
_SEGMENTS = 45  # the solar model's piecewise polynomials over elevation


@cache
def _data() -> dict[str, np.ndarray]:
    with np.load(DATA) as d:
        return {k: d[k] for k in d.files}


@dataclass(frozen=True)
class SkyState:
    """The model's 9 parameters A..I and radiance scale per channel, for one sun."""

    params: np.ndarray  # (3, 9)
    radiance: np.ndarray  # (3,)


def _bernstein(x: float) -> np.ndarray:
    """The six quintic Bernstein weights at x (the control points' weights)."""
    return np.array([math.comb(5, i) * (1 - x) ** (5 - i) * x**i for i in range(6)])


def _levels(turbidity: float) -> tuple[int, int, float]:
    lo = min(int(math.floor(turbidity)), 9)  # levels 1..10 at indices 0..9
    return lo - 1, min(lo, 9), turbidity - lo


def sky_state(elevation: float, turbidity: float, albedo: tuple[float, float, float]) -> SkyState:
    """Parameters for a sun `elevation` radians above the horizon (0..pi/2), turbidity
    1..10 and ground albedo per channel 0..1: Bezier in (elevation/(pi/2))^(1/3) over the
    control points, linear in turbidity between levels and in albedo between 0 and 1."""
    d = _data()
    x = (max(elevation, 0.0) / (math.pi / 2)) ** (1 / 3)
    i0, i1, t = _levels(turbidity)
    params = np.empty((3, 9))
    rad = np.empty(3)
    w = _bernstein(x)
    for c in range(3):
        p = (1 - t) * d["sky_params"][c, :, i0] + t * d["sky_params"][c, :, i1]  # (2, 6, 9)
        r = (1 - t) * d["sky_radiance"][c, :, i0] + t * d["sky_radiance"][c, :, i1]  # (2, 6)
        a = albedo[c]
        params[c] = (1 - a) * (w @ p[0]) + a * (w @ p[1])
        rad[c] = (1 - a) * float(w @ r[0]) + a * float(w @ r[1])
    return SkyState(params, rad * CIE_Y_NORMALIZATION)


def _solar(elevation: np.ndarray, cos_psi: np.ndarray, turbidity: float) -> np.ndarray:
    """Limb-darkened solar radiance (..., 3), seen at view `elevation` radians, where
    cos_psi is the cosine of the angle from the disc's centre seen from the sun's centre."""
    d = _data()["sun_radiance"]
    i0, i1, t = _levels(turbidity)
    table = (1 - t) * d[i0] + t * d[i1]  # (45, 3, 4, 6)
    e = np.clip(elevation, 0.0, math.pi / 2)
    seg = np.minimum(np.floor(np.cbrt(2 * e / math.pi) * _SEGMENTS), _SEGMENTS - 1).astype(int)
    x = e - math.pi / 2 * (seg / _SEGMENTS) ** 3
    xk = x[..., None] ** np.arange(4)
    pj = cos_psi[..., None] ** np.arange(6)
    return np.einsum("...ckj,...k,...j->...c", table[seg], xk, pj)


def sun_irradiance(sun_elevation: float, turbidity: float, n: int = 24) -> np.ndarray:
    """RGB irradiance of the sun's disc on a plane facing it: its limb-darkened radiance
    integrated over the disc (Gauss-Legendre in the cone's cos and in azimuth)."""
    nodes, weights = np.polynomial.legendre.leggauss(n)
    cos_cut = math.cos(SUN_HALF_APERTURE)
    cos_t = 0.5 * ((1 - cos_cut) * nodes + (1 + cos_cut))
    phi = math.pi * (nodes + 1)
    ct, ph = np.meshgrid(cos_t, phi, indexing="ij")
    st = np.sqrt(1 - ct * ct)
    # Directions in the sun's frame: z towards the sun, y in the vertical plane.
    el = np.arcsin(
        np.clip(st * np.sin(ph) * math.cos(sun_elevation) + ct * math.sin(sun_elevation), -1.0, 1.0)
    )
    # The angle from the disc's centre seen from the sun's centre, for limb darkening.
    cos_psi = np.sqrt(np.maximum(1 - (st / math.sin(SUN_HALF_APERTURE)) ** 2, 0.0))
    rad = _solar(el, cos_psi, turbidity) * (SUN_RGB_SCALE * CIE_Y_NORMALIZATION)
    w = np.outer(weights, weights)[..., None] * ct[..., None]
    jac = 0.5 * (1 - cos_cut) * math.pi
    return np.asarray((rad * w).sum(axis=(0, 1)) * jac)
