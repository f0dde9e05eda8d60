"""POST /batches against a live server: a grid batch ends done with the same bytes as single
POST /cubemap renders, a re-run renders nothing, bad batches are 422 naming the place, and
the status, events and archive routes answer as documented."""

from __future__ import annotations

import asyncio
import json
import uuid
from pathlib import Path
from typing import Any

import httpx
import pytest

from app.batches import service as service_module
from app.batches.errors import BatchOutputTooLarge
from app.validation_pool import ValidationPool
from tests.service.conftest import LiveServer, asgi_app, run_server

from .conftest import (
    all_items,
    archive,
    grid_batch,
    manifest,
    mesh_scene,
    scene,
    state,
    submit,
    wait_for,
)

PROBLEM = "application/problem+json"


@pytest.fixture(scope="module")
def reference_server(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """A second server with its own cache: single renders that share nothing with batches."""
    with run_server(tmp_path_factory.mktemp("reference"), workers=2) as live:
        yield live


def test_grid_batch_matches_single_renders(
    batch_server: LiveServer, reference_server: LiveServer
) -> None:
    body = grid_batch((3, 2, 2))
    with batch_server.client() as http, reference_server.client() as ref:
        created = submit(http, body)
        assert created["total"] == 12
        assert created["status_url"] == f"/batches/{created['id']}"
        final = wait_for(http, created["id"])
        assert (final["status"], final["done"], final["failed"]) == ("done", 12, 0)
        items = all_items(http, created["id"])
        assert [i["index"] for i in items] == list(range(12))
        zf = archive(http, created["id"])
        doc = manifest(zf)
        assert doc["count"] == 12 and doc["total"] == 12 and doc["missing"] == []
        files = [p["file"] for p in doc["probes"]]
        assert zf.namelist() == [*files, "manifest.json"]
        assert files == sorted(files) and len(set(files)) == 12
        for item, probe in zip(items, doc["probes"], strict=True):
            single = ref.post(
                "/cubemap",
                json={**body["defaults"], "scene": body["scene"], "position": item["position"]},
            )
            assert single.status_code == 200 and single.headers["x-cache"] == "miss"
            data = zf.read(probe["file"])
            assert data == single.content, probe["file"]
            assert single.headers["etag"] == f'"{item["key"]}"' == f'"{probe["key"]}"'
            assert probe["position"] == item["position"] and probe["name"] == item["name"]
            assert probe["bytes"] == len(data) and probe["format"] == "png"
            assert probe["seam"] == "fov" and probe["lookup_scale"] == 31 / 32
            assert probe["conventions"] == doc["conventions"]
            assert item["url"] == f"/cubemap/{item['key']}.png"
            assert http.get(item["url"]).content == data
    # x fastest, then y, then z; count 1 would sit midway.
    assert [p["cell"] for p in doc["probes"][:4]] == [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]]
    assert doc["probes"][1]["position"] == [0.0, 0.5, -2.0]


def test_resubmitting_renders_nothing_and_ends_at_once(batch_server: LiveServer) -> None:
    body = grid_batch((2, 2, 1))
    with batch_server.client() as http:
        first = submit(http, body)
        wait_for(http, first["id"])
        renders = batch_server.renders()
        again = submit(http, body)
        final = wait_for(http, again["id"], timeout=10)
        assert again["id"] != first["id"]
        assert (final["status"], final["done"]) == ("done", 4)
        assert batch_server.renders() == renders  # every item came from the store
        keys = [i["key"] for i in all_items(http, first["id"])]
        assert [i["key"] for i in all_items(http, again["id"])] == keys


def _problem(response: httpx.Response) -> dict[str, Any]:
    assert response.status_code == 422, response.text
    assert response.headers["content-type"] == PROBLEM
    return dict(response.json())


def test_bad_batches_name_the_place(batch_server: LiveServer) -> None:
    good = {"position": [0.0, 1.0, 0.0]}
    base = {"scene": scene(), "defaults": {"size": 16}}
    cases: list[tuple[dict[str, Any], str, str]] = [
        ({**base, "probes": []}, "probes", "at least one"),
        (base, "probes", "'probes'"),
        ({**base, "probes": [good] * 1_000_000}, "probes", "1000000 probes, at most 10000"),
        (
            {**base, "grid": {"min": [0, 0, 0], "max": [1, 1, 1], "count": [100, 100, 100]}},
            "grid.count",
            "at most 10000",
        ),
        ({**base, "probes": [good] * 7 + [{**good, "size": 0}]}, "probes[7].size", "at least 1"),
        (
            {**base, "grid": {"min": [0, 0, 0], "max": [1, 1, 1], "count": [3, 0, 2]}},
            "grid.count[1]",
            "greater than or equal to 1",
        ),
        ({**base, "probes": [good, {**good, "bogus": 1}]}, "probes[1].bogus", "Extra"),
        ({**base, "probes": [{"name": "x"}]}, "probes[0].position", "required"),
        ({**base, "defaults": {"size": 9999}, "probes": [good]}, "defaults.size", "at most"),
        (
            {"scene": {"objects": [{"type": "sphere", "radius": -1}]}, "probes": [good]},
            "scene.objects[0].center",
            "required",
        ),
        ({**base, "probes": [{**good, "name": "../../etc"}]}, "probes[0].name", "letters"),
    ]
    with batch_server.client(timeout=120) as http:
        for body, field, words in cases:
            text = json.dumps(body, separators=(",", ":"))  # 10^6 probes fit the body limit
            sent = http.post("/batches", content=text, headers={"Content-Type": "application/json"})
            problem = _problem(sent)
            assert problem["type"] == "urn:cubeprobe:problem:invalid-request"
            fields = [e["field"] for e in problem["errors"]]
            assert field in fields, (field, problem)
            assert words in problem["detail"], (words, problem["detail"])
        # The same bodies as POST /cubemap gives: malformed JSON is 400, not JSON is 415.
        bad_json = http.post("/batches", content=b"{", headers={"Content-Type": "application/json"})
        assert bad_json.status_code == 400 and bad_json.headers["content-type"] == PROBLEM
        nan = http.post(
            "/batches", content=b'{"probes": [{"position": [NaN, 0, 0]}]}',
            headers={"Content-Type": "application/json"},
        )  # fmt: skip
        assert nan.status_code == 422 and "probes[0].position[0]" in nan.text  # as /cubemap
        assert (
            http.post("/batches", content=b"{}", headers={"Content-Type": "text/plain"}).status_code
            == 415
        )
        huge = {
            **base,
            "defaults": {"size": 2048},
            "grid": {"min": [0] * 3, "max": [1] * 3, "count": [10, 10, 10]},
        }
        too_big = _problem(http.post("/batches", json=huge))
        assert too_big["type"] == "urn:cubeprobe:problem:output-too-large"
        assert "CUBEPROBE_BATCH_MAX_OUTPUT_BYTES" in too_big["detail"]


def test_unknown_and_malformed_ids(batch_server: LiveServer) -> None:
    with batch_server.client() as http:
        for path in ("", "/events", "/archive"):
            missing = http.get(f"/batches/{'0' * 32}{path}")
            assert missing.status_code == 404 and missing.headers["content-type"] == PROBLEM
            assert missing.json()["type"] == "urn:cubeprobe:problem:batch-not-found"
        assert http.delete(f"/batches/{'0' * 32}").status_code == 404
        assert http.get("/batches/not-an-id").status_code == 422


def test_pages_and_events(slow_server: LiveServer) -> None:
    # Renders sleep SLOW_RENDER_S (5 items on 2 workers: 0.3 s at least) and the exposure is
    # new, so nothing is cached: the stream opens while items are still to finish.
    defaults = {
        **grid_batch((1, 1, 1))["defaults"],
        "exposure": 1.0 + uuid.uuid4().int % 10**6 / 1e9,
    }
    body = {
        "scene": scene(),
        "defaults": defaults,
        "probes": [{"position": [float(i), 1.0, 0.0], "name": f"p{i}"} for i in range(5)],
    }
    with slow_server.client() as http:
        created = submit(http, body)
        events: list[tuple[str, dict[str, Any]]] = []
        with http.stream("GET", created["events_url"]) as stream:
            assert stream.headers["content-type"].startswith("text/event-stream")
            name = ""
            for line in stream.iter_lines():
                if line.startswith("event: "):
                    name = line.removeprefix("event: ")
                elif line.startswith("data: "):
                    events.append((name, json.loads(line.removeprefix("data: "))))
        assert events[-1][0] == "end" and events[-1][1]["status"] == "done"
        assert all(n == "progress" for n, _ in events[:-1])
        dones = [d["done"] for _, d in events]
        assert dones == sorted(dones) and dones[-1] == 5
        # The stream opens with the state (item null), then reports every item that finishes
        # after it subscribed, once; one finishing between subscribing and reading the state
        # is in both, so at least 5 - done-at-open are reported, never one twice.
        assert events[0][1]["item"] is None and events[0][1]["done"] < 5, "opened too late"
        finished = [d["item"]["index"] for _, d in events[1:] if d["item"]]
        assert len(finished) == len(set(finished)) >= 5 - events[0][1]["done"], finished
        assert set(finished) <= set(range(5))
        page = state(http, created["id"], offset=2, limit=2)
        assert [i["name"] for i in page["items"]] == ["p2", "p3"]
        assert page["next"] == f"/batches/{created['id']}?offset=4&limit=2"
        assert state(http, created["id"], offset=4, limit=2)["next"] is None
        # A stream opened after the end answers the state and `end` at once.
        late = http.get(created["events_url"]).text
        assert late.count("event: progress") == 1 and late.rstrip().split("\n")[-2] == "event: end"


def test_batch_routes_need_the_api_key(tmp_path: Path) -> None:
    key = "batch-test-key-123"
    with run_server(tmp_path, workers=1, api_keys=[key]) as live, live.client() as http:
        body = grid_batch((1, 1, 1))
        assert http.post("/batches", json=body).status_code == 401
        auth = {"Authorization": f"Bearer {key}"}
        created = http.post("/batches", json=body, headers=auth)
        assert created.status_code == 202
        assert http.get(created.json()["status_url"]).status_code == 401
        assert http.get(created.json()["status_url"], headers=auth).status_code == 200


def test_unusable_data_directory_leaves_single_renders_working(tmp_path: Path) -> None:
    blocker = tmp_path / "not-a-directory"  # nobody, root included, can create below a file
    blocker.write_text("x")
    with run_server(tmp_path, workers=1, data_dir=blocker / "data") as live, live.client() as http:
        assert http.post("/cubemap", json={"size": 8}).status_code == 200
        refused = http.post("/batches", json=grid_batch((1, 1, 1)))
        assert refused.status_code == 503 and refused.headers["content-type"] == PROBLEM
        assert refused.json()["type"] == "urn:cubeprobe:problem:batches-unavailable"
        assert http.get(f"/batches/{'0' * 32}").status_code == 503


def test_deeply_nested_json_is_malformed_as_for_cubemap(batch_server: LiveServer) -> None:
    """json.loads gives up on deep nesting with RecursionError, not ValueError: still a 400,
    parsed on the event loop (small body) or in a thread (large one)."""
    headers = {"Content-Type": "application/json"}
    with batch_server.client() as http:
        for depth in (100_000, 200_000):  # 200 KB and 400 KB: both sides of the inline limit
            body = b"[" * depth + b"]" * depth
            single = http.post("/cubemap", content=body, headers=headers)
            sent = http.post("/batches", content=body, headers=headers)
            assert sent.status_code == single.status_code == 400, sent.text
            assert sent.headers["content-type"] == PROBLEM
            assert (
                sent.json()["type"]
                == single.json()["type"]
                == "urn:cubeprobe:problem:malformed-json"
            )
            assert "recursion" in sent.json()["detail"]


def test_big_bodies_are_validated_off_the_event_loop(tmp_path: Path, monkeypatch: Any) -> None:
    """By body size, not probe count: one probe of a big mesh is slow to validate too. Small
    bodies are expanded on the loop, big ones in a validation process."""
    on_loop: list[bool] = []

    def recording(*args: Any) -> Any:
        try:
            asyncio.get_running_loop()
            on_loop.append(True)
        except RuntimeError:
            on_loop.append(False)
        raise BatchOutputTooLarge("stop here: nothing to render")

    in_child: list[str] = []

    async def child(_: Any, fn: Any, *args: Any) -> tuple[str, Any]:
        in_child.append(fn.__name__)  # handed to a validation process (app/validation_pool.py)
        return "too-large", "stop here: nothing to render"

    monkeypatch.setattr(service_module, "expand", recording)
    monkeypatch.setattr(ValidationPool, "run", child)
    small = {"scene": scene(), "probes": [{"position": [0.0, 1.0, 0.0]}]}
    big = {**small, "scene": mesh_scene(10_000)}
    assert len(json.dumps(big)) > 256 * 1024
    with asgi_app(tmp_path) as (_, client):
        for body in (small, big):
            assert client.post("/batches", json=body).status_code == 422
    assert on_loop == [True] and in_child == ["expand_body"]
