"""filter "lambertian" and "ggx" against quadrature in numpy (tests/ibl/quadrature.py), read
back with ktx-parse or Pillow; edges checked at every level."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.analytic import shared_texels, srgb8
from tests.readers import faces_from_image, levels_from_ktx2, png_pixels

from . import quadrature
from .common import (
    BLACK,
    DIRECTION_SKY,
    ktx2_levels,
    level_directions,
    render,
    texel_weights,
)

# Direction sky: radiance 0.5 + 0.5 d, a linear function of the direction.


@pytest.mark.parametrize("seam", ["fov", "none"])
def test_lambertian_direction_sky_is_half_plus_n_over_three(seam: str) -> None:
    data = render(
        size=32,
        format="ktx2",
        pixel="rgba16f",
        filter="lambertian",
        seam=seam,
        mipmaps=True,
        scene=DIRECTION_SKY,
    )
    levels, info = ktx2_levels(data)
    assert info["filter"] == "lambertian" and info["samples"] > 0
    # The definition, by quadrature (not the closed form): both must agree.
    n = level_directions(8, seam)
    ref = quadrature.irradiance_over_pi(lambda d: 0.5 + 0.5 * d, n, points=128)
    assert np.abs(ref - (0.5 + n / 3)).max() < 1e-3
    for lev in levels:
        d = level_directions(lev.shape[1], seam)
        want = 0.5 + d / 3
        if lev.shape[1] == 1 and seam == "fov":
            want = want.mean(axis=0, keepdims=True)  # a fov 1x1 level is the cube's mean
        assert np.abs(lev[..., :3] - want).max() < 0.01, lev.shape
        assert np.all(lev[..., 3] == 1.0)


def test_lambertian_png_cross() -> None:
    data = render(size=16, layout="cross-vertical", filter="lambertian", scene=DIRECTION_SKY)
    faces = faces_from_image(png_pixels(data), "cross-vertical").astype(np.int64)
    want = srgb8(0.5 + level_directions(16, "fov") / 3)
    assert np.abs(faces[..., :3] - want).max() <= 2
    assert np.all(faces[..., 3] == 255)


def test_ggx_linear_environment_every_level() -> None:
    """Level L equals 0.5 + 0.5 k(alpha) R with alpha = (L/(levels-1))^2 and k by quadrature."""
    data = render(size=64, format="ktx2", pixel="rgba16f", filter="ggx", scene=DIRECTION_SKY)
    levels, info = ktx2_levels(data)
    assert [lev.shape[1] for lev in levels] == [64, 32, 16, 8, 4, 2, 1]
    records = info["levels"]
    assert [r["roughness"] for r in records] == pytest.approx([i / 6 for i in range(7)])
    assert records[0]["samples"] == 0 and all(r["samples"] > 0 for r in records[1:])
    for record, lev in zip(records, levels, strict=True):
        n = lev.shape[1]
        d = level_directions(n, "fov")
        k = quadrature.k_linear(record["roughness"] ** 2) if record["level"] else 1.0
        want = 0.5 + 0.5 * k * d
        if n == 1:
            want = want.mean(axis=0, keepdims=True)
        assert np.abs(lev[..., :3] - want).max() < 0.01, (record, np.abs(lev[..., :3] - want).max())
    # The rough end really is blurred: k(1) is far from 1.
    assert quadrature.k_linear(1.0) < 0.7


SUN = np.array([0.6, 0.45, -0.66]) / np.linalg.norm([0.6, 0.45, -0.66])
SUN_RADIANCE = 20.0


def sun_scene() -> dict:
    """A small bright disc: an emissive sphere of angular radius asin(0.1) = 5.7 degrees."""
    sphere = {
        "type": "sphere",
        "center": (10 * SUN).tolist(),
        "radius": 1.0,
        "segments": [128, 64],
        "material": {"color": [0, 0, 0], "emissive": [SUN_RADIANCE] * 3},
    }
    return {**BLACK, "objects": [sphere]}


def test_ggx_sun_energy_and_lobe_width() -> None:
    """Every level against the disc convolved with the GGX kernel by quadrature, texel by
    texel: energy (integral over the sphere), lobe width (mean of 1 - R.s) and the worst
    texel. Measured (the chain filters its own fov level 0): energy within 4 %, width within
    22 % (level 2; filtered importance sampling widens narrow lobes a little), worst texel
    within 5 % of the peak."""
    data = render(
        size=64, format="ktx2", pixel="rgba16f", filter="ggx", samples=4, scene=sun_scene()
    )
    levels, info = ktx2_levels(data)
    radius = math.asin(0.1)
    for record, lev in list(zip(info["levels"], levels, strict=True))[:-1]:  # not 1x1
        n = lev.shape[1]
        d = level_directions(n, "fov")
        w = texel_weights(n, "fov")[None]
        got = lev[..., 0]
        energy = (got * w).sum()
        if record["level"] == 0:  # the rendered disc itself
            cap = 2 * math.pi * (1 - math.cos(radius))
            assert energy == pytest.approx(SUN_RADIANCE * cap, rel=0.01)
            continue
        alpha = record["roughness"] ** 2
        ref = SUN_RADIANCE * quadrature.disc_prefiltered(d, SUN, radius, alpha)
        energy_ref = (ref * w).sum()
        width = 1 - (got * w * (d @ SUN)).sum() / energy
        width_ref = 1 - (ref * w * (d @ SUN)).sum() / energy_ref
        worst = np.abs(got - ref).max() / ref.max()
        assert energy == pytest.approx(energy_ref, rel=0.05), record
        assert width == pytest.approx(width_ref, rel=0.25), record
        assert worst < 0.08, record


@pytest.mark.parametrize("filter_", ["ggx", "lambertian"])
def test_edges_match_at_every_level(filter_: str) -> None:
    from tests.scenes import edge_scene

    data = render(
        size=32,
        format="ktx2",
        pixel="rgba16f",
        filter=filter_,
        mipmaps=True,
        scene=edge_scene(),
    )
    levels, _ = ktx2_levels(data)
    assert len(levels) == 6
    for lev in levels[:-1]:
        for group in shared_texels(lev.shape[1]):
            values = np.array([lev[t] for t in group])
            assert np.array_equal(values, np.broadcast_to(values[0], values.shape))
    assert np.all(levels[-1] == levels[-1][0])  # 1x1: one value on all faces
    assert np.ptp(levels[1][..., :3]) > 0.05  # not a flat map


def test_filter_computes_equal_edges_before_averaging() -> None:
    """Twin edge texels get the same direction bits, so the GPU gives them the same value:
    the averaging afterwards changes nothing (it is a guarantee, not a blur)."""
    from renderer.ibl import RadianceCube
    from renderer.ibl.probe import radiance_faces
    from renderer.ibl.roughness_filter import CubeFilter
    from renderer.ibl.samples import ggx_table
    from renderer.render.face_render import get_renderer
    from renderer.validate import validate_request
    from tests.scenes import edge_scene

    renderer = get_renderer()
    req = validate_request({"size": 32, "scene": edge_scene()})
    cube = RadianceCube(renderer.ctx, radiance_faces(renderer, req, 32))
    try:
        raw = CubeFilter(renderer.ctx).level(cube, ggx_table(0.4, 64, 32), 16, "fov")
    finally:
        cube.release()
    worst = max(np.abs(np.array([raw[t] for t in g]) - raw[g[0]]).max() for g in shared_texels(16))
    assert worst <= 1e-6 * max(1.0, float(np.abs(raw).max()))


@pytest.mark.parametrize("seam", ["fov", "none"])
def test_ggx_level0_is_the_unfiltered_probe(seam: str) -> None:
    from tests.scenes import edge_scene

    common = {"size": 16, "format": "ktx2", "pixel": "rgba16f", "seam": seam}
    filtered, _ = ktx2_levels(render(filter="ggx", scene=edge_scene(), **common))
    plain = levels_from_ktx2(render(scene=edge_scene(), **common))
    assert np.array_equal(filtered[0], plain[0].astype(np.float64))
    assert len(filtered) == 5 and not np.array_equal(filtered[1][0, 0], filtered[0][0, 0])


def test_lambertian_equirect() -> None:
    from tests.analytic import equirect_directions

    img = png_pixels(render(size=16, layout="equirect", filter="lambertian", scene=DIRECTION_SKY))
    assert img.shape == (16, 32, 4)
    want = srgb8(0.5 + equirect_directions(32, 16) / 3)
    assert np.abs(img[..., :3].astype(np.int64) - want).max() <= 2


def test_a_fov_level0_serves_as_the_source() -> None:
    """A linear power-of-two fov chain filters its own level 0 (one render, not two): read
    through the lookup correction, it gives what a 90-degree source of the same sky gives.
    Measured on the direction sky at 64: within 0.0006; without the correction 0.003."""
    from renderer.ibl import RadianceCube, prefilter_ggx
    from renderer.ibl.probe import radiance_faces
    from renderer.render.face_render import get_renderer
    from renderer.validate import validate_request

    renderer = get_renderer()
    req = validate_request(
        {"size": 64, "format": "ktx2", "pixel": "rgba16f", "scene": DIRECTION_SKY}
    )
    chains = []
    for faces, seam in (
        (radiance_faces(renderer, req, 64), "none"),
        (renderer.render(req)[0], "fov"),
    ):
        cube = RadianceCube(renderer.ctx, faces, seam)
        try:
            chains.append(prefilter_ggx(cube, 64, "fov", (64, 128)))
        finally:
            cube.release()
    for level, (square, stretched) in enumerate(zip(*chains, strict=True), start=1):
        assert np.abs(square[..., :3] - stretched[..., :3]).max() < 0.0015, level
    # The request takes that path (its KTX2 says so) and keeps level 0 the unfiltered probe.
    data = render(size=64, format="ktx2", pixel="rgba16f", filter="ggx", scene=DIRECTION_SKY)
    levels, info = ktx2_levels(data)
    assert info["sourceSeam"] == "fov" and info["sourceSize"] == 64
    plain = levels_from_ktx2(render(size=64, format="ktx2", pixel="rgba16f", scene=DIRECTION_SKY))
    assert np.array_equal(levels[0], plain[0].astype(np.float64))
    # rgba8 (sRGB8, no HDR) renders a linear seam-"none" source of its own.
    _, info8 = ktx2_levels(render(size=64, format="ktx2", filter="ggx", scene=DIRECTION_SKY))
    assert info8["sourceSeam"] == "none"
