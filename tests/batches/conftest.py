"""Fixtures for batch tests: real `cubeprobe serve` processes (tests/service/conftest.py's
run_server) with two workers, and helpers with bounded waits. Every server is stopped by
its fixture; every wait has a deadline."""

from __future__ import annotations

import io
import json
import uuid
import zipfile
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.service.conftest import LiveServer, run_server
from tests.waiting import wait_until

WAIT_S = 90.0
SLOW_RENDER_S = 0.1  # the slow server's per-render delay (CPTEST_RENDER_DELAY_S, tests/hooks)


def scene() -> dict[str, Any]:
    return {
        "background": {"type": "gradient"},
        "lights": [{"type": "directional", "direction": [-0.4, -1.0, -0.3]}],
        "objects": [
            {"type": "sphere", "center": [0.0, 0.0, -3.0], "radius": 1.0},
            {"type": "box", "center": [2.0, 0.0, 0.0]},
            {"type": "plane", "center": [0.0, -1.0, 0.0], "size": [20.0, 20.0]},
        ],
    }


def mesh_scene(triangles: int) -> dict[str, Any]:
    """A strip of `triangles` triangles: a scene whose JSON is large however few probes."""
    positions = [[float(i // 2), float(i % 2), -5.0] for i in range(triangles + 2)]
    indices = [[i, i + 1, i + 2] for i in range(triangles)]
    return {"objects": [{"type": "mesh", "positions": positions, "indices": indices}]}


def unique_defaults(size: int = 32, **fields: Any) -> dict[str, Any]:
    """Defaults no other test uses (a unique exposure), so every item is a cache miss."""
    return {"size": size, "exposure": 1.0 + (uuid.uuid4().int % 10_000_000) / 1e9, **fields}


def grid_batch(count: tuple[int, int, int], **defaults: Any) -> dict[str, Any]:
    return {
        "scene": scene(),
        "defaults": unique_defaults(**defaults),
        "grid": {"min": [-2.0, 0.5, -2.0], "max": [2.0, 2.0, 2.0], "count": list(count)},
    }


def submit(http: httpx.Client, body: dict[str, Any]) -> dict[str, Any]:
    response = http.post("/batches", json=body)
    assert response.status_code == 202, response.text
    return dict(response.json())


def state(http: httpx.Client, batch_id: str, **params: Any) -> dict[str, Any]:
    response = http.get(f"/batches/{batch_id}", params=params)
    assert response.status_code == 200, response.text
    return dict(response.json())


def wait_for(
    http: httpx.Client,
    batch_id: str,
    until: Callable[[dict[str, Any]], bool] = lambda s: bool(s["ended"]),
    timeout: float = WAIT_S,
) -> dict[str, Any]:
    last: list[dict[str, Any]] = []

    def reached() -> dict[str, Any] | None:
        last[:] = [state(http, batch_id, limit=0)]
        return last[0] if until(last[0]) else None

    return wait_until(reached, timeout, lambda: f"batch {batch_id}, still {last}")


def all_items(http: httpx.Client, batch_id: str) -> list[dict[str, Any]]:
    items: list[dict[str, Any]] = []
    offset = 0
    while True:
        page = state(http, batch_id, offset=offset, limit=50)
        items += page["items"]
        if not page["next"]:
            return items
        offset = items[-1]["index"] + 1


def archive(http: httpx.Client, batch_id: str) -> zipfile.ZipFile:
    response = http.get(f"/batches/{batch_id}/archive")
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/zip"
    return zipfile.ZipFile(io.BytesIO(response.content))


def manifest(zf: zipfile.ZipFile) -> dict[str, Any]:
    return dict(json.loads(zf.read("manifest.json")))


@pytest.fixture(scope="session")
def batch_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """Two workers, default batch settings."""
    with run_server(tmp_path_factory.mktemp("batches"), workers=2) as live:
        yield live


@pytest.fixture(scope="session")
def slow_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """Two workers that sleep SLOW_RENDER_S before each render, so batches take long enough
    to interrupt, cancel and race against."""
    with run_server(
        tmp_path_factory.mktemp("slow"), workers=2, test_render_delay_s=SLOW_RENDER_S
    ) as live:
        yield live


@pytest.fixture
def start_server(tmp_path: Path) -> Callable[..., AbstractContextManager[LiveServer]]:
    """A dedicated server on this test's own data directory: `with start_server(...)`."""
    return lambda **settings: run_server(tmp_path, **settings)
