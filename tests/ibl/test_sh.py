"""format "sh" against quadrature of analytic environments, with the basis written out here
from three.js SphericalHarmonics3.getBasisAt (its constants, its order)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from . import quadrature
from .common import BLACK, DIRECTION_SKY, render


def three_basis(d: np.ndarray) -> np.ndarray:
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack(
        [
            np.full_like(x, 0.282095),
            0.488603 * y,
            0.488603 * z,
            0.488603 * x,
            1.092548 * x * y,
            1.092548 * y * z,
            0.315392 * (3 * z * z - 1),
            1.092548 * x * z,
            0.546274 * (x * x - y * y),
        ],
        axis=-1,
    )


def sphere_quadrature(radiance, points: int = 400) -> np.ndarray:
    """(9, 3): integral of L(w) Y_i(w) dw, product midpoint rule in (theta, phi)."""
    t = (np.arange(points) + 0.5) / points * math.pi
    p = (np.arange(2 * points) + 0.5) / (2 * points) * 2 * math.pi
    tt, pp = np.meshgrid(t, p, indexing="ij")
    w = (np.sin(tt) * (math.pi / points) ** 2).reshape(-1)
    d = np.stack([np.sin(tt) * np.cos(pp), np.cos(tt), np.sin(tt) * np.sin(pp)], -1).reshape(-1, 3)
    return np.einsum("nk,nc,n->kc", three_basis(d), radiance(d), w)


def coefficients(**fields) -> tuple[np.ndarray, dict]:
    doc = json.loads(render(format="sh", **fields))
    return np.array(doc["coefficients"]), doc


def test_document_shape() -> None:
    c, doc = coefficients(size=16, position=[1, 2, 3], scene=DIRECTION_SKY)
    assert c.shape == (9, 3)
    assert doc["basis"] == "three.js SphericalHarmonics3" and doc["space"] == "world, +Y up"
    assert doc["position"] == [1, 2, 3]


def test_direction_sky() -> None:
    c, _ = coefficients(size=64, scene=DIRECTION_SKY)
    want = sphere_quadrature(lambda d: 0.5 + 0.5 * d)
    assert np.abs(c - want).max() < 2e-3
    # A linear sky lies in bands 0 and 1, so three.js's getAt gives it back exactly.
    d = np.array([[0.6, 0.0, 0.8], [0.0, -1.0, 0.0], [-0.48, 0.6, -0.64]])
    assert np.abs(three_basis(d) @ c - (0.5 + 0.5 * d)).max() < 2e-3


def test_two_colour_hemisphere() -> None:
    """Blue-white sky above, an emissive ground plane (reaching the far plane) below."""
    top, bottom = np.array([0.2, 0.4, 1.0]), np.array([1.0, 0.5, 0.0])
    ground = {
        "type": "plane",
        "center": [0, -1.0, 0],
        "size": [1e5, 1e5],
        "material": {"color": [0, 0, 0], "emissive": bottom.tolist()},
    }
    scene = {
        "background": {"type": "color", "color": top.tolist()},
        "ambient": [0, 0, 0],
        "sky_light": 0.0,  # the ground emits only (its 4% dielectric reflection off)
        "objects": [ground],
    }
    c, _ = coefficients(size=64, far=1e6, scene=scene)
    want = sphere_quadrature(lambda d: np.where(d[:, 1:2] > 0, top, bottom))
    assert np.abs(c - want).max() < 0.01 * want[0].max()
    # Only the constant and the y terms: by symmetry every other coefficient is 0.
    assert want[1] == pytest.approx(0.488603 * math.pi * (top - bottom), rel=1e-3)


def test_bright_disc() -> None:
    s = np.array([-0.3, 0.5, 0.81])
    s /= np.linalg.norm(s)
    sphere = {
        "type": "sphere",
        "center": (10 * s).tolist(),
        "radius": 1.0,
        "segments": [128, 64],
        "material": {"color": [0, 0, 0], "emissive": [30.0, 30.0, 30.0]},
    }
    c, _ = coefficients(size=128, samples=4, scene={**BLACK, "objects": [sphere]})
    radius = math.asin(0.1)
    want = np.zeros(9)
    for k in range(9):  # integral of Y_k over the disc: the polar rule of quadrature.py
        want[k] = 30.0 * _disc_integral(lambda d, k=k: three_basis(d)[..., k], s, radius)
    assert np.abs(c[:, 0] - want).max() < 0.02 * abs(want[0])


def _disc_integral(f, centre: np.ndarray, radius: float, points: int = 64) -> float:
    e1 = np.cross(centre, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(centre, e1)
    rho = (np.arange(points) + 0.5) / points * radius
    phi = (np.arange(2 * points) + 0.5) / (2 * points) * 2 * math.pi
    rr, pp = np.meshgrid(rho, phi, indexing="ij")
    w = np.sin(rr) * (radius / points) * (math.pi / points)
    d = (
        np.cos(rr)[..., None] * centre
        + (np.sin(rr) * np.cos(pp))[..., None] * e1
        + (np.sin(rr) * np.sin(pp))[..., None] * e2
    )
    return float((f(d) * w).sum())


def test_quadrature_helper_agrees_with_irradiance_identity() -> None:
    """Cross-check of the references: irradiance from SH (three.js getIrradianceAt factors)
    of the direction sky equals (1/pi)-scaled irradiance by direct quadrature, times pi."""
    c = sphere_quadrature(lambda d: 0.5 + 0.5 * d)
    n = np.array([[0.0, 0.0, 1.0], [0.6, 0.8, 0.0]])
    band = np.array([math.pi] + [2 * math.pi / 3] * 3 + [math.pi / 4] * 5)
    sh_irradiance = (three_basis(n) * band) @ c
    direct = quadrature.irradiance_over_pi(lambda d: 0.5 + 0.5 * d, n, points=128) * math.pi
    assert np.abs(sh_irradiance - direct).max() < 1e-3


def test_engine_conversion_in_the_readme_gives_irradiance_over_pi() -> None:
    """The README's conversion to Unity's SphericalHarmonicsL2 / Filament's irradiance SH:
    evaluated with the bare polynomials (as those engines' shaders do) it must give
    (1/pi) * irradiance, here by direct quadrature of a two-colour sky."""
    c = sphere_quadrature(lambda d: np.where(d[:, 1:2] > 0.3, [2.0, 1.0, 0.5], [0.1, 0.2, 0.3]))
    k = [0.282095, 0.488603, 0.488603, 0.488603, 1.092548, 1.092548, 0.315392, 1.092548, 0.546274]
    a = [1.0, 2 / 3, 2 / 3, 2 / 3, 0.25, 0.25, 0.25, 0.25, 0.25]
    engine = np.array([[c[i][ch] * k[i] * a[i] for ch in range(3)] for i in range(9)])
    n = np.array([[0.0, 1.0, 0.0], [0.6, 0.0, -0.8], [0.0, -1.0, 0.0]])
    x, y, z = n.T
    poly = np.stack(
        [np.ones_like(x), y, z, x, x * y, y * z, 3 * z * z - 1, x * z, x * x - y * y], -1
    )
    direct = quadrature.irradiance_over_pi(
        lambda d: np.where(d[:, 1:2] > 0.3, [2.0, 1.0, 0.5], [0.1, 0.2, 0.3]), n, points=200
    )
    # Nine coefficients hold irradiance to within a few percent of its range (Ramamoorthi).
    assert np.abs(poly @ engine - direct).max() < 0.03 * direct.max()
    # A uniform sky of radiance C gives coefficient 0 = C (Unity's AddAmbientLight).
    uniform = sphere_quadrature(lambda d: np.ones((len(d), 3)))
    assert uniform[0] * k[0] * a[0] == pytest.approx([1.0, 1.0, 1.0], rel=1e-4)
