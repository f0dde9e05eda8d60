"""Face arrangements, equirect resampling, the faces ZIP and the sRGB helpers."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable

import numpy as np
import pytest
from PIL import Image

from renderer.encode import layouts
from renderer.encode.srgb import (
    SRGB8_TO_LINEAR,
    linear_to_srgb,
    linear_to_srgb8,
    srgb8_to_linear,
    srgb_to_linear,
)
from tests.analytic import texel_directions

PX, NX, PY, NY, PZ, NZ = range(6)
# Expected placements written out independently of the module: face -> (cell row, cell col).
CROSS_H = {PY: (0, 1), NX: (1, 0), PZ: (1, 1), PX: (1, 2), NZ: (1, 3), NY: (2, 1)}
CROSS_V = {PY: (0, 1), NX: (1, 0), PZ: (1, 1), PX: (1, 2), NY: (2, 1), NZ: (3, 1)}


def tagged_faces(n: int) -> np.ndarray:
    """Texel (face f, row r, col c) = (f + 1, r, c, 255): position and orientation readable."""
    assert n <= 256
    faces = np.empty((6, n, n, 4), dtype=np.uint8)
    faces[..., 0] = np.arange(1, 7, dtype=np.uint8)[:, None, None]
    faces[..., 1] = np.arange(n, dtype=np.uint8)[None, :, None]
    faces[..., 2] = np.arange(n, dtype=np.uint8)[None, None, :]
    faces[..., 3] = 255
    return faces


def tile(img: np.ndarray, n: int, r: int, c: int) -> np.ndarray:
    return img[r * n : (r + 1) * n, c * n : (c + 1) * n]


def direction_sky(n: int, seam: str) -> np.ndarray:
    d = texel_directions(n, seam)
    faces = np.empty((6, n, n, 4), dtype=np.uint8)
    faces[..., :3] = linear_to_srgb8(0.5 * d + 0.5)
    faces[..., 3] = 255
    return faces


def solid_faces(n: int) -> np.ndarray:
    colours = np.array(
        [[255, 0, 0], [0, 255, 255], [0, 255, 0], [255, 0, 255], [0, 0, 255], [255, 255, 0]],
        dtype=np.uint8,
    )
    faces = np.empty((6, n, n, 4), dtype=np.uint8)
    faces[..., :3] = colours[:, None, None, :]
    faces[..., 3] = 255
    return faces


def expected_equirect_directions(w: int, h: int) -> np.ndarray:
    c = np.arange(w) + 0.5
    r = np.arange(h) + 0.5
    phi = 2 * np.pi * c / w - np.pi
    theta = np.pi / 2 - np.pi * r / h
    phi, theta = np.meshgrid(phi, theta)
    return np.stack(
        [np.cos(theta) * np.sin(phi), np.sin(theta), -np.cos(theta) * np.cos(phi)], axis=-1
    )


# ---------------------------------------------------------------- tile layouts


@pytest.mark.parametrize("n", [1, 4, 7])
def test_cross_horizontal_geometry(n: int) -> None:
    faces = tagged_faces(n)
    img = layouts.cross_horizontal(faces)
    assert img.shape == (3 * n, 4 * n, 4) and img.dtype == np.uint8
    filled = np.zeros((3, 4), dtype=bool)
    for f, (r, c) in CROSS_H.items():
        assert np.array_equal(tile(img, n, r, c), faces[f]), f"face {f} misplaced or rotated"
        filled[r, c] = True
    for r, c in zip(*np.nonzero(~filled), strict=True):
        assert not tile(img, n, r, c).any(), "empty cells must be (0, 0, 0, 0)"


@pytest.mark.parametrize("n", [1, 4, 7])
def test_cross_vertical_geometry(n: int) -> None:
    faces = tagged_faces(n)
    img = layouts.cross_vertical(faces)
    assert img.shape == (4 * n, 3 * n, 4) and img.dtype == np.uint8
    filled = np.zeros((4, 3), dtype=bool)
    for f, (r, c) in CROSS_V.items():
        expected = faces[f, ::-1, ::-1] if f == NZ else faces[f]
        assert np.array_equal(tile(img, n, r, c), expected), f"face {f} misplaced or rotated"
        filled[r, c] = True
    for r, c in zip(*np.nonzero(~filled), strict=True):
        assert not tile(img, n, r, c).any(), "empty cells must be (0, 0, 0, 0)"
    if n > 1:
        # -Z's original top-left texel (row 0, col 0) must sit at the tile's bottom right.
        assert tuple(tile(img, n, 3, 1)[-1, -1]) == (NZ + 1, 0, 0, 255)


@pytest.mark.parametrize("n", [1, 5])
def test_strips(n: int) -> None:
    faces = tagged_faces(n)
    h = layouts.strip_horizontal(faces)
    v = layouts.strip_vertical(faces)
    assert h.shape == (n, 6 * n, 4) and v.shape == (6 * n, n, 4)
    for f in range(6):
        assert np.array_equal(h[:, f * n : (f + 1) * n], faces[f])
        assert np.array_equal(v[f * n : (f + 1) * n], faces[f])


def _shared_edges_continuous(img: np.ndarray, n: int, cells: dict[int, tuple[int, int]]) -> bool:
    """Every pair of tiles touching in the image shows the same directions along the seam."""
    occupied = set(cells.values())
    pairs = 0
    for r, c in occupied:
        if (r, c + 1) in occupied:
            left, right = tile(img, n, r, c), tile(img, n, r, c + 1)
            pairs += 1
            if not np.allclose(left[:, -1], right[:, 0], atol=1e-12):
                return False
        if (r + 1, c) in occupied:
            upper, lower = tile(img, n, r, c), tile(img, n, r + 1, c)
            pairs += 1
            if not np.allclose(upper[-1], lower[0], atol=1e-12):
                return False
    assert pairs == 5
    return True


@pytest.mark.parametrize("n", [2, 5, 8])
def test_crosses_are_continuous_across_every_seam(n: int) -> None:
    # With seam "fov" the edge texels of adjacent faces look along the very same directions,
    # so laying out the direction table itself must give identical texels across each seam.
    dirs = texel_directions(n, "fov")
    h = layouts.cross_horizontal(dirs)
    assert _shared_edges_continuous(h, n, CROSS_H)
    # The horizontal cross also wraps around: -Z's right edge meets -X's left edge.
    assert np.allclose(tile(h, n, 1, 3)[:, -1], tile(h, n, 1, 0)[:, 0])
    v = layouts.cross_vertical(dirs)
    assert _shared_edges_continuous(v, n, CROSS_V)
    # Discrimination check: without the 180-degree turn the -Y/-Z edge would not match.
    unrotated = v.copy()
    unrotated[3 * n :, n : 2 * n] = dirs[NZ]
    assert not _shared_edges_continuous(unrotated, n, CROSS_V)


@pytest.mark.parametrize(
    ("forward", "inverse"),
    [
        (layouts.cross_horizontal, layouts.faces_from_cross_horizontal),
        (layouts.cross_vertical, layouts.faces_from_cross_vertical),
        (layouts.strip_horizontal, layouts.faces_from_strip_horizontal),
        (layouts.strip_vertical, layouts.faces_from_strip_vertical),
    ],
)
@pytest.mark.parametrize("n", [1, 3, 16])
def test_inverse_helpers_round_trip(
    forward: Callable[[np.ndarray], np.ndarray], inverse: Callable[[np.ndarray], np.ndarray], n: int
) -> None:
    faces = tagged_faces(n)
    back = inverse(forward(faces))
    assert back.shape == faces.shape and back.dtype == faces.dtype
    assert np.array_equal(back, faces)


def test_inverse_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError):
        layouts.faces_from_cross_horizontal(np.zeros((12, 15, 4), np.uint8))
    with pytest.raises(ValueError):
        layouts.faces_from_cross_vertical(np.zeros((12, 12, 4), np.uint8))


def test_layouts_reject_bad_faces() -> None:
    with pytest.raises(ValueError):
        layouts.cross_horizontal(np.zeros((5, 4, 4, 4), np.uint8))
    with pytest.raises(ValueError):
        layouts.strip_vertical(np.zeros((6, 4, 3, 4), np.uint8))


def test_arrange_dispatch() -> None:
    faces = tagged_faces(4)
    for name, fn in [
        ("cross-horizontal", layouts.cross_horizontal),
        ("cross-vertical", layouts.cross_vertical),
        ("strip-horizontal", layouts.strip_horizontal),
        ("strip-vertical", layouts.strip_vertical),
    ]:
        assert np.array_equal(layouts.arrange(faces, name, "fov"), fn(faces))
        assert np.array_equal(layouts.arrange(faces, name.replace("-", "_"), "none"), fn(faces))
    sky = direction_sky(8, "none")
    assert np.array_equal(layouts.arrange(sky, "equirect", "none"), layouts.equirect(sky, "none"))
    with pytest.raises(ValueError):
        layouts.arrange(faces, "faces", "fov")
    with pytest.raises(ValueError):
        layouts.arrange(faces, "octahedral", "fov")


# ---------------------------------------------------------------- equirect


@pytest.mark.parametrize("seam", ["fov", "none"])
@pytest.mark.parametrize("n", [64, 65, 128])
def test_equirect_direction_sky(n: int, seam: str) -> None:
    out = layouts.equirect(direction_sky(n, seam), seam)  # type: ignore[arg-type]
    assert out.shape == (n, 2 * n, 4) and out.dtype == np.uint8
    expected = linear_to_srgb8(0.5 * expected_equirect_directions(2 * n, n) + 0.5)
    err = np.abs(out[..., :3].astype(int) - expected.astype(int))
    assert err.max() <= 1
    assert (out[..., 3] == 255).all()


@pytest.mark.parametrize(("made", "read"), [("fov", "none"), ("none", "fov")])
def test_equirect_seam_mapping_matters(made: str, read: str) -> None:
    # Reading faces with the wrong texel mapping must break the 1-step bound above, so that
    # test really checks the per-seam mapping.
    n = 64
    out = layouts.equirect(direction_sky(n, made), read)  # type: ignore[arg-type]
    expected = linear_to_srgb8(0.5 * expected_equirect_directions(2 * n, n) + 0.5)
    assert np.abs(out[..., :3].astype(int) - expected.astype(int)).max() > 1


@pytest.mark.parametrize("seam", ["fov", "none"])
def test_equirect_orientation(seam: str) -> None:
    n = 32
    faces = solid_faces(n)
    out = layouts.equirect(faces, seam)  # type: ignore[arg-type]
    h, w = out.shape[:2]
    assert np.array_equal(out[h // 2, w // 2], faces[NZ, 0, 0])  # centre looks toward -Z
    assert np.array_equal(out[h // 2, 3 * w // 4], faces[PX, 0, 0])  # +X to its right
    assert np.array_equal(out[h // 2, w // 4], faces[NX, 0, 0])
    assert np.array_equal(out[h // 2, 0], faces[PZ, 0, 0])  # behind the viewer
    assert (out[0] == faces[PY, 0, 0]).all()  # top row looks up
    assert (out[-1] == faces[NY, 0, 0]).all()


def test_equirect_directions_helper() -> None:
    d = layouts.equirect_directions(16, 8)
    assert np.allclose(d, expected_equirect_directions(16, 8))
    assert np.allclose(layouts.equirect_directions(16, 8, slice(3, 5)), d[3:5])


def test_equirect_small_and_invalid() -> None:
    one = solid_faces(1)
    out = layouts.equirect(one, "none")
    assert out.shape == (1, 2, 4)
    with pytest.raises(ValueError):
        layouts.equirect(one, "fov")
    with pytest.raises(ValueError):
        layouts.equirect(solid_faces(4), "bogus")  # type: ignore[arg-type]


def test_equirect_interpolates_in_linear_light() -> None:
    # Black and white columns: halfway between them the linear mean (0.5) encodes to 188,
    # whereas averaging the bytes would give 128.
    n = 4
    faces = np.zeros((6, n, n, 4), dtype=np.uint8)
    faces[..., 3] = 255
    faces[NZ, :, 2:, :3] = 255  # -Z's right half white (its right is -X's side)
    d = np.array([[0.0, 0.0, -1.0]])  # -Z centre: sc = 0, x = 1.5 (between cols 1 and 2)
    got = layouts.sample_faces(faces, d, "fov")[0]
    assert tuple(got[:3]) == (188, 188, 188) and got[3] == 255
    assert linear_to_srgb8(0.5) == 188


@pytest.mark.slow
def test_equirect_2048() -> None:
    n = 2048
    faces = solid_faces(n)
    out = layouts.equirect(faces, "fov")
    assert out.shape == (2048, 4096, 4)
    assert np.array_equal(out[n // 2, n], faces[NZ, 0, 0])
    assert np.array_equal(out[n // 2, 3 * n // 2], faces[PX, 0, 0])


# ---------------------------------------------------------------- faces zip


def test_faces_zip() -> None:
    faces = direction_sky(16, "fov")
    faces[2, 3:5, 4:9] = 0  # some transparent texels
    data = layouts.faces_zip(faces)
    assert data == layouts.faces_zip(faces.copy())  # deterministic bytes
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert zf.testzip() is None
        infos = zf.infolist()
        assert [i.filename for i in infos] == [
            "px.png",
            "nx.png",
            "py.png",
            "ny.png",
            "pz.png",
            "nz.png",
        ]
        for f, info in enumerate(infos):
            assert info.date_time == (1980, 1, 1, 0, 0, 0)
            with Image.open(io.BytesIO(zf.read(info))) as im:
                assert im.mode == "RGBA" and im.size == (16, 16)
                assert np.array_equal(np.asarray(im), faces[f])


# ---------------------------------------------------------------- sRGB helpers


def test_srgb_round_trip_all_bytes() -> None:
    b = np.arange(256)
    assert np.array_equal(linear_to_srgb8(SRGB8_TO_LINEAR), b)
    assert np.array_equal(srgb8_to_linear(b), SRGB8_TO_LINEAR)


def test_srgb_reference_values() -> None:
    # IEC 61966-2-1 piecewise curve: linear segment below 0.04045 (encoded), power above.
    assert srgb_to_linear(0.04045) == pytest.approx(0.04045 / 12.92)
    assert srgb_to_linear(0.5) == pytest.approx(0.214041140, abs=1e-9)
    assert linear_to_srgb(0.0031308) == pytest.approx(0.0031308 * 12.92)
    assert linear_to_srgb(0.214041140) == pytest.approx(0.5, abs=1e-9)
    assert linear_to_srgb(1.0) == pytest.approx(1.0)
    assert SRGB8_TO_LINEAR[0] == 0.0 and SRGB8_TO_LINEAR[255] == pytest.approx(1.0)
    # Clipping and round-to-nearest.
    assert linear_to_srgb8(np.array([-1.0, 2.0])).tolist() == [0, 255]
    x = np.linspace(0, 1, 10001)
    assert np.array_equal(linear_to_srgb8(x), np.floor(linear_to_srgb(x) * 255 + 0.5))
    assert np.all(np.diff(SRGB8_TO_LINEAR) > 0)
