"""Spherical harmonics (3 bands, 9 coefficients) of a radiance cube, in numpy.

Order and normalisation are three.js SphericalHarmonics3's: the real SH basis
Y00, Y1-1 (y), Y10 (z), Y11 (x), Y2-2 (xy), Y2-1 (yz), Y20 (3z^2-1), Y21 (xz), Y22 (x^2-y^2),
and each coefficient is the integral of L(w) Y_i(w) dw over the sphere (radiance, not
irradiance: three.js applies the cosine-lobe factors when it shades).
"""

from __future__ import annotations

import math

import numpy as np

from ..conventions import face_directions

C0 = 0.5 * math.sqrt(1.0 / math.pi)
C1 = math.sqrt(3.0 / (4.0 * math.pi))
C2 = 0.5 * math.sqrt(15.0 / math.pi)
C20 = 0.25 * math.sqrt(5.0 / math.pi)
C22 = 0.25 * math.sqrt(15.0 / math.pi)


def sh_basis(d: np.ndarray) -> np.ndarray:
    """(..., 9) basis values at unit directions (..., 3)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack(
        [
            np.full_like(x, C0),
            C1 * y,
            C1 * z,
            C1 * x,
            C2 * x * y,
            C2 * y * z,
            C20 * (3.0 * z * z - 1.0),
            C2 * x * z,
            C22 * (x * x - y * y),
        ],
        axis=-1,
    )


def _area(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    # Solid angle of the face rectangle from the centre to (x, y) on the unit-distance plane.
    return np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))


def texel_solid_angles(n: int) -> np.ndarray:
    """(n, n) exact solid angle of each texel of a 90-degree face (they sum to 4*pi / 6)."""
    edges = np.linspace(-1.0, 1.0, n + 1)
    x0, x1 = edges[:-1][None, :], edges[1:][None, :]
    y0, y1 = edges[:-1][:, None], edges[1:][:, None]
    return _area(x1, y1) - _area(x0, y1) - _area(x1, y0) + _area(x0, y0)


def sh9(faces: np.ndarray) -> np.ndarray:
    """(9, 3) coefficients of linear (6, N, N, >=3) faces rendered with seam "none"."""
    n = faces.shape[1]
    d = face_directions(n, "none")  # (6, n, n, 3)
    w = texel_solid_angles(n)[None, :, :, None]  # exact per-texel weights
    basis = sh_basis(d) * w  # (6, n, n, 9)
    rgb = np.asarray(faces[..., :3], dtype=np.float64)
    return np.einsum("fijk,fijc->kc", basis, rgb)
