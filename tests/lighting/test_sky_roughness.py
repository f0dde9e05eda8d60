"""Sky light, specular (README "Sky light and bounces"): the environment GGX-prefiltered by
roughness, read at lod = roughness * (levels - 1) of its chain (32 texels a face, so level L
of 6 holds roughness L / 5 at texel centres, and a lod between levels blends the two).

A white metal sphere under the direction sky (radiance 0.5 w + 0.5): at the texel facing
the probe, N = V = R = +Z. The prefiltered lobe averages the sky, so blue / red - 1 is the
lobe's mean cosine k(roughness) (the split-sum factor F0 * A + B scales both channels and
cancels). The reference integrates the Karis lobe (n = v = r, alpha = roughness^2, weighted
by n.l) in numpy, and shrinks it as the level's texels do: at a face centre a level of s x s
texels blends the four centres half a texel off the axis (mean cosine 1 / sqrt(1 + 2 / s^2)).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.lighting.test_sky_light import linear_faces, sphere_request

N = 33  # odd: the centre texel of the -Z face looks straight at the sphere's centre
LEVELS = 6  # log2(32) + 1


def lobe_mean_cosine(roughness: float) -> float:
    """E[n.l] over L = reflect(-n, h), h ~ D_ggx(h) (n.h), weighted by n.l > 0."""
    if roughness == 0.0:
        return 1.0
    a2 = roughness**4
    theta = np.linspace(0.0, np.pi / 2, 200_001)[1:-1]
    c = np.cos(theta)
    d = a2 / (np.pi * ((a2 - 1.0) * c * c + 1.0) ** 2)
    nl = 2.0 * c * c - 1.0
    w = d * c * np.maximum(nl, 0.0) * np.sin(theta)
    return float((w * nl).sum() / w.sum())


def level_k(level: int) -> float:
    size = 32 >> level
    texels = 1.0 if size == 1 else 1.0 / np.sqrt(1.0 + 2.0 / size**2)
    return lobe_mean_cosine(level / (LEVELS - 1)) * texels


def expected_k(roughness: float) -> float:
    lod = roughness * (LEVELS - 1)
    lo = min(int(lod), LEVELS - 2)
    t = lod - lo
    return (1.0 - t) * level_k(lo) + t * level_k(lo + 1)


@pytest.mark.parametrize("roughness", [0.2, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
def test_roughness_reads_its_prefiltered_level(roughness: float) -> None:
    metal = {"color": [1, 1, 1], "roughness": roughness, "metallic": 1.0}
    body = sphere_request(N, metal, {"type": "direction"}, np.array([0.0, 0.0, -3.0]), bounces=0)
    red, green, blue = linear_faces(body)[5, N // 2, N // 2]
    assert abs(red - green) < 5e-3 * red  # the lobe is symmetric about R (half floats)
    k = 2.0 * blue / (red + green) - 1.0
    assert abs(k - expected_k(roughness)) < 0.01, (k, expected_k(roughness))


def test_the_reference_tells_the_levels_apart() -> None:
    """The check has room: neighbouring roughnesses differ by more than its tolerance."""
    ks = [expected_k(r) for r in (0.4, 0.5, 0.6, 0.7, 0.8)]
    assert np.all(np.diff(ks) < -0.03)
