"""Big render targets are split into groups of faces, so a request the limits allow renders
within the driver's per-resource limit; the images are those of one six-face atlas (up to a
rare texel one step off: window coordinates round a little differently elsewhere)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import renderer.render.face_render as fr
from renderer.render.face_render import face_groups, get_renderer
from renderer.validate import validate_request
from tests.scenes import edge_scene

SIX = [(0, 1, 2, 3, 4, 5)]


def test_face_groups_keep_each_target_within_the_limits() -> None:
    # rgba8 at 1024 without anti-aliasing: one SRGB8 + depth atlas of 48 MiB.
    assert face_groups(1024, 4 + 4, 16384) == SIX
    # samples 8 at 2048 on llvmpipe: 4x MSAA of a 2x2 supersampled RGBA32F face = 4096^2.
    texel = (16 + 4) * 4
    groups = face_groups(4096, texel, 16384)
    assert groups == [(f,) for f in range(6)]
    # llvmpipe refuses a resource over 2 GiB (a single 4096^2 4x RGBA32F face is 1 GiB):
    # every group face_groups hands out, at every size the limits allow, fits.
    for m in (1024, 2048, 4096):
        for g in face_groups(m, texel, 16384):
            assert len(g) * m * m * texel <= 2 << 30, (m, g)
            assert len(g) * m <= 16384
    # The atlas height is bounded too: 6 x 4096 > 16384, 3 x 4096 fits.
    assert face_groups(4096, 1, 16384) == [(0, 1, 2), (3, 4, 5)]
    assert face_groups(4096, 1, 8192) == [(0, 1), (2, 3), (4, 5)]


@pytest.mark.parametrize(
    "extra",
    [
        {"size": 24},
        {"size": 24, "samples": 4},
        {"size": 16, "samples": 8},
        {"size": 32, "format": "ktx2", "mipmaps": True},
        {"size": 20, "format": "ktx2", "pixel": "rgba16f", "samples": 4, "seam": "none"},
    ],
)
@pytest.mark.parametrize("group", [3, 2, 1])
def test_grouped_faces_render_the_same_as_one_atlas(
    monkeypatch: pytest.MonkeyPatch, extra: dict[str, Any], group: int
) -> None:
    req = validate_request({"position": [0.0, 0.5, 0.0], "scene": edge_scene(), **extra})
    renderer = get_renderer()
    whole = renderer.render(req)
    seen: list[list[tuple[int, ...]]] = []

    def grouped(m: int, texel_bytes: int, max_dim: int) -> list[tuple[int, ...]]:
        seen.append([tuple(range(i, i + group)) for i in range(0, 6, group)])
        return seen[-1]

    monkeypatch.setattr(fr, "face_groups", grouped)
    split = renderer.render(req)
    assert seen and all(len(g) == 6 // group for g in seen)
    # A face drawn at another place in the atlas rounds its vertices' window coordinates a
    # little differently, so a rare texel may move by one step; nothing more.
    for a, b in zip(whole, split, strict=True):
        diff = np.abs(a.astype(np.float64) - b.astype(np.float64))
        assert diff.max() <= (1 if a.dtype == np.uint8 else 1e-3 * max(1.0, np.abs(a).max()))
        assert (diff > 0).mean() < 1e-3


def test_a_target_the_driver_refuses_releases_what_it_allocated(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    renderer = get_renderer()
    ctx = renderer.ctx
    made: list[Any] = []
    for name in ("renderbuffer", "texture", "depth_renderbuffer"):
        real = getattr(ctx, name)

        def record(*args: Any, _real: Any = real, **kwargs: Any) -> Any:
            made.append(_real(*args, **kwargs))
            return made[-1]

        monkeypatch.setattr(ctx, name, record)

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("the framebuffer is not complete")

    monkeypatch.setattr(ctx, "framebuffer", refuse)
    req = validate_request({"size": 37, "samples": 4, "scene": {}})  # a size not cached yet
    with pytest.raises(RuntimeError):
        renderer.render(req)
    monkeypatch.undo()
    assert made and all(type(obj.mglo).__name__ == "InvalidObject" for obj in made)
    assert renderer.render(req)[0].shape == (6, 37, 37, 4)  # and the renderer still works


def test_cached_render_targets_stay_within_their_byte_bound(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    renderer = get_renderer()
    monkeypatch.setattr(renderer.targets, "max_bytes", 1 << 20)
    renderer.render(validate_request({"size": 200, "samples": 4, "scene": {}}))
    assert renderer.targets.nbytes <= 1 << 20  # its 4x MSAA float atlas alone is 20 MiB
