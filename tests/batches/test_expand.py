"""Batch expansion without a server: items are exactly the single requests they stand for
(same validation, same cache key), grids are ordered x fastest, errors name their place."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from app.batches.errors import BatchOutputTooLarge
from app.batches.expand import expand
from app.batches.manifest import member_name
from renderer.cache_key import cache_key
from renderer.limits import RenderLimits
from renderer.validate import error_lines, validate_request

from .conftest import scene

LIMITS = RenderLimits()
BIG = 1 << 50


def _expand(body: dict[str, Any], max_items: int = 10_000, max_bytes: int = BIG) -> Any:
    return expand(body, LIMITS, max_items, max_bytes, 512 << 20)


def _errors(body: dict[str, Any], **kwargs: Any) -> list[str]:
    with pytest.raises(ValidationError) as info:
        _expand(body, **kwargs)
    return error_lines(info.value)


def test_items_are_the_single_requests_they_stand_for() -> None:
    body = {
        "scene": scene(),
        "defaults": {"size": 64, "format": "ktx2", "exposure": 2},
        "probes": [
            {"position": [0, 1, 0], "name": "a"},
            {"position": [-0.0, 1e-300, 3], "mipmaps": True, "supercompression": "zstd"},
            {"position": [1, 2, 3], "pixel": "rgba16f", "size": 16, "seam": "none"},
        ],
    }
    batch = _expand(body)
    for item, probe in zip(batch.items, body["probes"], strict=True):
        fields = {k: v for k, v in probe.items() if k != "name"}
        single = validate_request({**body["defaults"], "scene": body["scene"], **fields})
        assert item.key == cache_key(single) == cache_key(batch.request(item))
        assert batch.request(item) == single
        assert item.request == {**body["defaults"], **fields}
    assert [i.name for i in batch.items] == ["a", None, None]


vec = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=3)


@settings(max_examples=40, deadline=None)
@given(position=vec, exposure=st.floats(0.01, 100), size=st.integers(2, 64))
def test_keys_equal_the_renderer_cache_key(
    position: list[float], exposure: float, size: int
) -> None:
    body = {
        "scene": scene(),
        "defaults": {"exposure": exposure},
        "probes": [{"position": position, "size": size}],
    }
    batch = _expand(body)
    single = validate_request(
        {"scene": scene(), "exposure": exposure, "position": position, "size": size}
    )
    assert batch.items[0].key == cache_key(single)


def test_grid_order_positions_and_names() -> None:
    grid = {"min": [0, 0, 0], "max": [2, 1, 4], "count": [3, 1, 2]}
    batch = _expand({"scene": scene(), "grid": grid})
    positions = [i.req.position for i in batch.items]
    assert positions == [
        (0, 0.5, 0), (1, 0.5, 0), (2, 0.5, 0), (0, 0.5, 4), (1, 0.5, 4), (2, 0.5, 4),
    ]  # fmt: skip
    assert [i.name for i in batch.items][:2] == ["grid-0-0-0", "grid-1-0-0"]
    assert batch.items[4].meta["cell"] == [1, 0, 1]
    assert member_name(4, "grid-1-0-1", "png") == "00004-grid-1-0-1.png"
    assert member_name(12, None, "ktx2") == "00012.ktx2"


P = {"position": [0, 0, 0]}


def _grid(count: list[int], lo: list[float] | None = None) -> dict[str, Any]:
    return {"grid": {"min": lo or [0, 0, 0], "max": [1, 1, 1], "count": count}}


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ({"probes": []}, "probes: a batch needs at least one probe"),
        ({}, "probes: give 'probes' (a list) or 'grid'"),
        ({"probes": [P], **_grid([1, 1, 1])}, "grid: give 'probes' or 'grid', not both"),
        (_grid([0, 1, 1]), "grid.count[0]: Input should be greater"),
        (_grid([1, 1, 1], lo=[0, 2, 0]), "grid.max[1]: must be at least"),
        (_grid([50, 50, 5]), "grid.count: 12500 probes, at most 10000"),
        ({"probes": [P] * 7 + [{**P, "samples": 3}]}, "probes[7].samples:"),
        ({"defaults": {"near": 2}, "probes": [{**P, "far": 1}]}, "probes[0].far: must be"),
        ({"defaults": {"far": 1}, "probes": [{**P, "near": 2}]}, "defaults.far: must be"),
        ({"defaults": {"format": "ktx2"}, "probes": [{**P, "layout": "faces"}]},
         "probes[0].layout: applies to format 'png' only"),
        ({"defaults": P, "probes": [P]}, "defaults.position:"),
        ({"defaults": {"scene": {}}, "probes": [P]}, "defaults.scene:"),
        ({"probes": [{**P, "scene": {}}]}, "probes[0].scene: the scene is set once"),
        ({"probes": [{"position": [0, 0]}]}, "probes[0].position[2]: Field required"),
        ({"probes": [{**P, "name": ""}]}, "probes[0].name:"),
        ({"probes": ["not a probe"]}, "probes[0]: Input should be a valid dictionary"),
        ({"probes": [P], "extra": 1}, "extra: Extra inputs are not permitted"),
    ],
)  # fmt: skip
def test_errors_name_the_place(body: dict[str, Any], expected: str) -> None:
    lines = _errors({"scene": scene(), **body})
    assert any(line.startswith(expected) for line in lines), lines


def test_scene_errors_name_the_scene() -> None:
    body = {
        "scene": {"objects": [{"type": "box", "center": [0, 0, 0], "size": [1, -1, 1]}]},
        "probes": [{"position": [0, 0, 0]}],
    }
    assert _errors(body)[0].startswith("scene.objects[0].size[1]:")


def test_item_count_is_checked_before_the_items() -> None:
    lines = _errors({"scene": scene(), "probes": [{"bad": True}] * 11}, max_items=10)
    assert lines == ["probes: 11 probes, at most 10 (CUBEPROBE_BATCH_MAX_ITEMS)"]


def test_output_limits() -> None:
    body = {
        "scene": scene(),
        "defaults": {"size": 1024},
        "grid": {"min": [0] * 3, "max": [1] * 3, "count": [4, 1, 1]},
    }
    with pytest.raises(BatchOutputTooLarge, match="total about 192 MiB.*CUBEPROBE_BATCH_MAX"):
        _expand(body, max_bytes=100 << 20)
    one = {
        "scene": scene(),
        "probes": [
            {"position": [0, 0, 0]},
            {
                "position": [0, 0, 0],
                "size": 2048,
                "layout": "strip-horizontal",
                "samples": 4,
                "format": "png",
            },
        ],
    }
    with pytest.raises(BatchOutputTooLarge, match=r"probes\[1\]\.size: the output would be"):
        expand(one, LIMITS, 10, BIG, 64 << 20)
