"""Issue 2, check 1: with the direction sky every texel is 0.5*d + 0.5 for its own direction d,
in every output, read back with independent readers."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.analytic import (
    direction_sky,
    direction_sky_footprint,
    equirect_directions,
    srgb8,
    with_shared_edges_averaged,
)
from tests.readers import FACE_OUTPUTS, empty_cells, levels_from_output, png_pixels

SIZES = [2, 3, 8, 64, 257, 512]
SEAMS = ["fov", "none"]
OUTPUTS = FACE_OUTPUTS
SKY = {"background": {"type": "direction"}}


def sky_request(size: int, seam: str, **fields: object):
    return validate_request({"size": size, "seam": seam, "scene": SKY, **fields})


def check_level(level: np.ndarray, expected_linear: np.ndarray) -> None:
    if level.dtype == np.uint8:
        got = level[..., :3].astype(np.int64)
        err = np.abs(got - srgb8(expected_linear)).max()
        assert err <= 1, f"{err} steps off"
        assert (level[..., 3] == 255).all()
    else:
        err = np.abs(level[..., :3].astype(np.float64) - expected_linear).max()
        assert err <= 2e-3, err
        assert (level[..., 3] == 1.0).all()


@pytest.mark.parametrize("seam", SEAMS)
@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("output", OUTPUTS, ids=lambda o: "-".join(map(str, o.values())))
def test_every_texel_matches_its_direction(size: int, seam: str, output: dict) -> None:
    req = sky_request(size, seam, **output)
    data = render_request(req).data
    (level,) = levels_from_output(req.format, req.layout, data)
    assert level.shape == (6, size, size, 4)
    check_level(level, direction_sky(size, seam))
    if req.layout.startswith("cross") and req.format == "png":
        for cell in empty_cells(png_pixels(data), req.layout):
            assert not cell.any(), "empty cells must be transparent black"


# Every size with both pixel formats; zstd (lossless: the same levels once inflated) at a
# power of two and an odd size, not again at 512, the costliest reference.
MIP_CASES = [(n, p, False) for n in (64, 257, 512) for p in ("rgba8", "rgba16f")] + [
    (64, "rgba8", True),
    (257, "rgba16f", True),
]


@pytest.mark.parametrize("seam", SEAMS)
@pytest.mark.parametrize(("size", "pixel", "zstd"), MIP_CASES)
def test_mip_levels(size: int, seam: str, pixel: str, zstd: bool) -> None:
    req = sky_request(
        size,
        seam,
        format="ktx2",
        pixel=pixel,
        mipmaps=True,
        supercompression="zstd" if zstd else "none",
    )
    levels = levels_from_output("ktx2", "", render_request(req).data)
    assert [lv.shape[1] for lv in levels] == [max(1, size >> i) for i in range(len(levels))]
    assert levels[-1].shape[1] == 1
    for lv in levels:
        n = lv.shape[1]
        if n >= 2:
            # A filtered texel is the mean over its footprint (a box around its own centre);
            # with seam fov, texels shared by adjacent faces hold the mean of their twins.
            ref = direction_sky_footprint(n, seam)
            check_level(lv, with_shared_edges_averaged(ref) if seam == "fov" else ref)
        if n >= 16 and (pixel == "rgba16f" or n >= 32):
            # ...which is its centre value, but for the darkest sRGB texels at 16x16 where the
            # footprint mean is about 2 steps above the centre value.
            check_level(lv, direction_sky(n, seam))


@pytest.mark.parametrize("seam", SEAMS)
@pytest.mark.parametrize("size", [64, 257])
def test_equirect(size: int, seam: str) -> None:
    req = sky_request(size, seam, layout="equirect")
    img = png_pixels(render_request(req).data)
    assert img.shape == (size, 2 * size, 4)
    d = equirect_directions(2 * size, size)
    err = np.abs(img[..., :3].astype(np.int64) - srgb8(0.5 * d + 0.5)).max()
    assert err <= 1, err
    assert (img[..., 3] == 255).all()
