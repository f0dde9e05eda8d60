"""Batches of probes of an uploaded glTF scene: items equal single renders, an unknown scene
is refused naming scene.gltf, and a scene an unfinished batch uses is neither evicted nor
deleted."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx

from tests.batches.conftest import archive, manifest, submit, unique_defaults, wait_for
from tests.gltf.builder import GltfBuilder, quad_arrays
from tests.service.conftest import LiveServer, run_server

GLB = {"Content-Type": "model/gltf-binary"}


def quad_scene(color: tuple[float, float, float], pad: int = 0) -> bytes:
    """An emissive quad in front of the origin; `pad` extra bytes of an unused buffer view
    make files of a chosen size (for the store's budget)."""
    b = GltfBuilder()
    pos, uv, idx = quad_arrays(4.0, 4.0)
    mat = b.add_material(base_color=(0.0, 0.0, 0.0, 1.0), emissive=color, metallic=0.0)
    mesh = b.add_mesh([b.primitive(pos, indices=idx, uv0=uv, material=mat)])
    b.add_node(mesh=mesh, translation=(0.0, 0.0, -2.0))
    if pad:
        b.add_buffer_view(bytes(pad))
    return b.glb()


def upload(http: httpx.Client, data: bytes) -> str:
    response = http.post("/scenes", content=data, headers=GLB)
    assert response.status_code in (200, 201), response.text
    return str(response.json()["id"])


def test_a_batch_of_an_uploaded_scene_matches_single_renders(batch_server: LiveServer) -> None:
    with batch_server.client() as http:
        scene_id = upload(http, quad_scene((0.2, 0.9, 0.4)))
        scene: dict[str, Any] = {"gltf": scene_id, "background": {"type": "gradient"}}
        defaults = unique_defaults(size=16)
        probes = [{"position": [0.0, 0.0, 0.0], "name": "centre"}, {"position": [0.5, 0.2, 0.0]}]
        created = submit(http, {"scene": scene, "defaults": defaults, "probes": probes})
        final = wait_for(http, created["id"])
        assert final["status"] == "done" and final["done"] == 2, final
        zf = archive(http, created["id"])
        entries = manifest(zf)["probes"]
        for probe, entry in zip(probes, entries, strict=True):
            body = {**defaults, "scene": scene, "position": probe["position"]}
            single = http.post("/cubemap", json=body)
            assert single.status_code == 200, single.text
            assert single.headers["etag"] == f'"{entry["key"]}"'
            assert single.headers["x-cache"] == "hit"  # the batch stored it
            assert zf.read(entry["file"]) == single.content


def test_a_batch_naming_an_unknown_scene_is_refused(batch_server: LiveServer) -> None:
    with batch_server.client() as http:
        body = {"scene": {"gltf": "cd" * 32}, "probes": [{"position": [0, 0, 0]}]}
        response = http.post("/batches", json=body)
        assert response.status_code == 422, response.text
        problem = response.json()
        assert problem["errors"][0]["field"] == "scene.gltf"
        assert "upload it with POST /scenes" in problem["errors"][0]["message"]


def test_an_unfinished_batch_keeps_its_scene_from_eviction_and_deletion(tmp_path: Path) -> None:
    pad = 40_000
    # Room for about two padded scenes: every further upload evicts the oldest unpinned one.
    with (
        run_server(
            tmp_path, workers=1, test_render_delay_s=0.4, scene_store_bytes=2 * pad + 20_000
        ) as live,
        live.client() as http,
    ):
        used = upload(http, quad_scene((1.0, 0.0, 0.0), pad))
        probes = [{"position": [0.1 * i, 0.0, 0.0]} for i in range(8)]
        created = submit(
            http, {"scene": {"gltf": used}, "defaults": unique_defaults(8), "probes": probes}
        )
        others = [upload(http, quad_scene((0.0, 0.1 * i, 0.0), pad)) for i in range(1, 4)]
        assert http.head(f"/scenes/{used}").status_code == 200  # pinned: not evicted
        assert http.head(f"/scenes/{others[0]}").status_code == 404  # the oldest unpinned went
        refused = http.delete(f"/scenes/{used}")
        assert refused.status_code == 409, refused.text
        assert refused.json()["type"] == "urn:cubeprobe:problem:scene-in-use"
        final = wait_for(http, created["id"])
        assert final["status"] == "done" and final["done"] == len(probes), final
        # Ended: the scene is an ordinary entry again, evicted as the oldest...
        upload(http, quad_scene((0.0, 0.0, 1.0), pad))
        upload(http, quad_scene((0.0, 0.0, 0.5), pad))
        assert http.head(f"/scenes/{used}").status_code == 404


def test_batch_keys_equal_the_renderer_cache_key_with_and_without_a_scene_file() -> None:
    from app.batches.keys import SceneKeys
    from renderer.cache_key import cache_key
    from renderer.request import RenderRequest, Scene

    for raw in ({"gltf": "ab" * 32, "ambient": [0.1, 0.2, 0.3]}, {"gltf": None}, {}):
        scene = Scene.model_validate(raw)
        req = RenderRequest.model_validate({"size": 8, "position": [1, 2, 3]})
        assert SceneKeys(scene).key(req) == cache_key(req.model_copy(update={"scene": scene}))
