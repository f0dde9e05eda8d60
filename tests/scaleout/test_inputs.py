"""What a remote (Celery) worker renders from inputs that are not in the task: a request body
over INLINE_BYTES (its summary travels, the body is staged in Redis), uploaded glTF scenes
and uploaded images (staged in Redis under content-addressed keys with a TTL).

One module-scoped cluster: Redis, one `cubeprobe worker` process (a short render delay, so a
test can act while a render is under way, and a triangle limit lower than the replicas', so
the worker's importer refuses a file the replicas accepted), remote replicas A and B, and a
local-pool server L whose renders are the reference bytes."""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Iterator
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import httpx
import numpy as np
import pytest

from app.http.request_body import INLINE_BYTES
from tests.service.conftest import LiveServer, run_server, unique_request
from tests.waiting import wait_until

from .conftest import RedisServer, run_redis, run_worker, worker_processes

pytestmark = pytest.mark.slow

GLTF = Path(__file__).resolve().parents[2].parent / "shared" / "gltf"
WORKER_DELAY_S = 0.3
WORKER_MAX_TRIANGLES = 100  # the replicas keep the default (2,000,000)


@dataclass
class Inputs:
    redis: RedisServer
    a: LiveServer
    b: LiveServer
    local: LiveServer


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Inputs]:
    tmp = tmp_path_factory.mktemp("inputs")
    with ExitStack() as stack:
        r = stack.enter_context(run_redis(tmp))
        stack.enter_context(
            run_worker(
                r, tmp, test_render_delay_s=WORKER_DELAY_S, max_triangles=WORKER_MAX_TRIANGLES
            )
        )
        servers = []
        for name, settings in (
            ("a", {"broker_url": r.url, "workers": 0}),
            ("b", {"broker_url": r.url, "workers": 0}),
            ("l", {"workers": 1}),
        ):
            (tmp / name).mkdir()
            servers.append(
                stack.enter_context(run_server(tmp / name, render_deadline_s=20, **settings))
            )
        yield Inputs(r, *servers)


def post(server: LiveServer, body: dict[str, Any] | bytes) -> httpx.Response:
    if isinstance(body, bytes):
        return httpx.post(
            f"{server.url}/cubemap",
            content=body,
            headers={"content-type": "application/json"},
            timeout=60,
        )
    return httpx.post(f"{server.url}/cubemap", json=body, timeout=60)


def wavy_mesh(n: int) -> dict[str, Any]:
    """An n x n grid of vertices, a wavy sheet 2 m in front of the probe (-Z)."""
    positions = [
        [round(-2 + 4 * i / (n - 1), 5), round(-2 + 4 * j / (n - 1), 5),
         round(-2 + 0.3 * math.sin(i / 3) * math.cos(j / 5), 5)]
        for j in range(n) for i in range(n)
    ]  # fmt: skip
    indices = []
    for j in range(n - 1):
        for i in range(n - 1):
            v = j * n + i
            indices += [[v, v + 1, v + n], [v + 1, v + n + 1, v + n]]
    return {
        "type": "mesh",
        "positions": positions,
        "indices": indices,
        "material": {"color": [0.9, 0.3, 0.1]},
    }


def test_a_body_over_inline_bytes_renders_the_full_request_remotely(inputs: Inputs) -> None:
    body = unique_request(size=16)
    body["scene"] = {
        "background": {"type": "color", "color": [0.1, 0.2, 0.4]},
        "lights": [{"type": "directional", "direction": [0, -1, -1], "intensity": 3}],
        "objects": [wavy_mesh(70)],
    }
    raw = json.dumps(body).encode()
    assert len(raw) > INLINE_BYTES  # validated in a child, sent on as a summary
    remote = post(inputs.a, raw)
    assert remote.status_code == 200, remote.text
    assert remote.headers["x-cache"] == "miss"
    local = post(inputs.local, raw)
    assert local.status_code == 200, local.text
    assert local.headers["etag"] == remote.headers["etag"]
    assert remote.content == local.content
    # and not the render of the empty scene the summary carries
    empty = dict(body, scene={"background": body["scene"]["background"]})
    assert post(inputs.local, empty).content != remote.content


def hdr_file(rgb: np.ndarray) -> bytes:
    """A Radiance .hdr written by OpenCV (as tests/service/test_images.py does)."""
    ok, buf = cv2.imencode(".hdr", np.ascontiguousarray(rgb[..., ::-1], dtype=np.float32))
    assert ok
    return buf.tobytes()


def sky_image(seed: int) -> bytes:
    """A 32 x 16 equirect sky, different for each seed."""
    rng = np.random.default_rng(seed)
    rows = np.linspace(0.2, 2.0, 16, dtype=np.float32)[:, None, None]
    return hdr_file(rows * rng.uniform(0.5, 1.5, size=(1, 32, 3)).astype(np.float32))


def upload(server: LiveServer, route: str, data: bytes, media_type: str) -> str:
    answer = httpx.post(
        f"{server.url}/{route}", content=data, headers={"content-type": media_type}, timeout=60
    )
    assert answer.status_code in (200, 201), answer.text
    return str(answer.json()["id"])


def staged(inputs: Inputs, kind: str, ident: str, timeout: float = 60) -> int:
    """The staged input's TTL in ms, once it is in Redis (the upload stages it soon after)."""
    client = inputs.redis.client()

    def ttl() -> int:
        return max(int(client.pttl(f"cubeprobe:input:{kind}:{ident}")), 0)

    return wait_until(ttl, timeout, f"{kind} {ident[:12]} staged")


def both(inputs: Inputs, body: dict[str, Any]) -> tuple[httpx.Response, httpx.Response]:
    """The render of `body` by remote replica A and by the local pool's L."""
    remote, local = post(inputs.a, body), post(inputs.local, body)
    assert remote.status_code == 200, remote.text
    assert local.status_code == 200, local.text
    assert remote.headers["etag"] == local.headers["etag"]
    # and the input shows: not the render of the default scene
    assert post(inputs.local, dict(body, scene={})).content != local.content
    return remote, local


def test_an_uploaded_gltf_scene_renders_remotely_as_locally(inputs: Inputs) -> None:
    glb = (GLTF / "BoxVertexColors" / "BoxVertexColors.glb").read_bytes()
    scene_id = upload(inputs.a, "scenes", glb, "model/gltf-binary")
    assert upload(inputs.local, "scenes", glb, "model/gltf-binary") == scene_id
    # staged on upload, before any probe, with the TTL every render refreshes
    assert 0 < staged(inputs, "scene", scene_id) <= 1800_000
    body = unique_request(size=16, position=[0, 0, 3], scene={"gltf": scene_id})
    remote, local = both(inputs, body)
    assert remote.content == local.content
    assert inputs.a.metric("cubeprobe_remote_inputs_total", outcome="hit") >= 1
    # B shares the Redis but not A's store: its scene checks need the file's summary, which
    # only A has, so B answers as it always did (README "Scale-out", "Inputs")
    elsewhere = post(inputs.b, body)
    assert elsewhere.status_code == 422, elsewhere.text
    assert elsewhere.json()["errors"][0]["field"] == "scene.gltf"


def test_an_uploaded_hdr_background_renders_remotely_as_locally(inputs: Inputs) -> None:
    image = sky_image(1)
    image_id = upload(inputs.a, "images", image, "image/vnd.radiance")
    assert upload(inputs.local, "images", image, "image/vnd.radiance") == image_id
    staged(inputs, "image", image_id)
    body = unique_request(size=16, scene={"background": {"type": "image", "image": image_id}})
    remote, local = both(inputs, body)
    assert remote.content == local.content
    # the same image through a big body (a summary): staged too, the same bytes; the
    # summary names the image, so it is staged before the task, not after a worker's miss
    big = dict(body, size=8, scene={**body["scene"], "objects": [wavy_mesh(70)]})
    raw = json.dumps(big).encode()
    assert len(raw) > INLINE_BYTES
    hits = inputs.a.metric("cubeprobe_remote_inputs_total", outcome="hit")
    remote, local = post(inputs.a, raw), post(inputs.local, raw)
    assert remote.status_code == local.status_code == 200, remote.text
    assert remote.content == local.content
    assert inputs.a.metric("cubeprobe_remote_inputs_total", outcome="hit") == hits + 1
    assert inputs.a.metric("cubeprobe_remote_inputs_total", outcome="missing") == 0


def test_an_input_gone_from_redis_mid_flight_is_staged_again(inputs: Inputs) -> None:
    image_id = upload(inputs.a, "images", sky_image(2), "image/vnd.radiance")
    staged(inputs, "image", image_id)
    client = inputs.redis.client()
    body = unique_request(size=16, scene={"background": {"type": "image", "image": image_id}})
    answer: list[httpx.Response] = []
    thread = threading.Thread(target=lambda: answer.append(post(inputs.a, body)))
    thread.start()
    wait_until(
        lambda: any(p["state"] == "busy" for p in worker_processes(inputs.redis)),
        what="the worker taking the task",
        interval=0.005,
    )
    # the replica refreshed it before sending; the worker reads it after its render delay
    assert client.delete(f"cubeprobe:input:image:{image_id}") == 1
    thread.join(timeout=60)
    assert answer and answer[0].status_code == 200, answer and answer[0].text
    assert inputs.a.metric("cubeprobe_remote_inputs_total", outcome="missing") == 1
    assert inputs.a.metric("cubeprobe_remote_inputs_total", outcome="restaged") == 1
    assert client.exists(f"cubeprobe:input:image:{image_id}")


def test_a_scene_the_workers_importer_refuses_is_a_422(inputs: Inputs) -> None:
    # 524 triangles: within the replica's limit (it accepts the upload and the request), over
    # the worker's CUBEPROBE_MAX_TRIANGLES, so the worker's importer refuses it
    glb = (GLTF / "OrientationTest" / "OrientationTest.glb").read_bytes()
    scene_id = upload(inputs.a, "scenes", glb, "model/gltf-binary")
    answer = post(inputs.a, unique_request(size=16, scene={"gltf": scene_id}))
    assert answer.status_code == 422, answer.text
    error = answer.json()["errors"][0]
    assert error["field"].startswith("scene.gltf"), error
    assert f"more than {WORKER_MAX_TRIANGLES} triangles" in error["message"], error
