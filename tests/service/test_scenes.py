"""POST /scenes and friends over HTTP (in-process app, real worker): upload round trips of
generated and sample files, 201/200, HEAD/GET/DELETE, 413 while streaming, every 422, no 5xx
for broken uploads, requests naming scene.gltf, and renders of an uploaded scene."""

from __future__ import annotations

import hashlib
import io
import json
import random
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from renderer.scenefile import load_scene_file
from tests.gltf.builder import GltfBuilder, costly_files, quad_arrays
from tests.gltf.ktx2_textures import basisu_quad, quadrant_ktx2
from tests.gltf.samples import SAMPLES
from tests.service.conftest import AsgiClient, asgi_app

SHARED = SAMPLES
GLB = {"Content-Type": "model/gltf-binary"}
GLTF = {"Content-Type": "model/gltf+json"}
MAX_TRIANGLES = 40_000  # every sample used here fits; Duck-Draco (4212) + 36224 does not


def emissive_quad(color: tuple[float, float, float] = (1.0, 0.0, 0.0)) -> GltfBuilder:
    """A 4 x 4 m quad at z = -2 facing the origin, black but emissive `color`."""
    b = GltfBuilder()
    pos, uv, idx = quad_arrays(4.0, 4.0)
    mat = b.add_material(base_color=(0.0, 0.0, 0.0, 1.0), emissive=color, metallic=0.0)
    mesh = b.add_mesh([b.primitive(pos, indices=idx, uv0=uv, material=mat)])
    b.add_node(mesh=mesh, translation=(0.0, 0.0, -2.0))
    return b


def dark(scene_id: str, **scene: Any) -> dict[str, Any]:
    return {
        "size": 16,
        "scene": {
            "gltf": scene_id,
            "background": {"type": "color", "color": [0, 0, 0]},
            "ambient": [0, 0, 0],
            **scene,
        },
    }


@pytest.fixture(scope="module")
def http(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AsgiClient]:
    with asgi_app(tmp_path_factory.mktemp("scenes"), workers=1, max_triangles=MAX_TRIANGLES) as (
        _,
        client,
    ):
        yield client


def upload(http: AsgiClient, data: bytes, headers: dict[str, str] = GLB) -> Any:
    return http.post("/scenes", content=data, headers=headers)


def assert_problem(response: Any, status: int, slug: str, field: str | None = None) -> dict:
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    body = response.json()
    assert body["type"] == f"urn:cubeprobe:problem:{slug}", body
    if field is not None:
        assert body["errors"][0]["field"] == field, body
    return dict(body)


def test_a_glb_round_trips_through_upload_get_head_and_delete(http: AsgiClient) -> None:
    data = emissive_quad((0.0, 1.0, 0.0)).glb()
    scene_id = hashlib.sha256(data).hexdigest()
    first = upload(http, data)
    assert first.status_code == 201, first.text
    info = first.json()
    assert info["id"] == scene_id and info["url"] == f"/scenes/{scene_id}"
    assert first.headers["location"] == info["url"]
    assert info["bytes"] == len(data) and info["media_type"] == "model/gltf-binary"
    assert (info["triangles"], info["nodes"], info["meshes"], info["materials"]) == (2, 1, 1, 1)
    assert (info["textures"], info["lights"]) == (0, 0)
    assert info["bounds"] == {"min": [-2.0, -2.0, -2.0], "max": [2.0, 2.0, -2.0]}
    assert info["extensions_used"] == [] and info["warnings"] == []
    again = upload(http, data)
    assert again.status_code == 200 and again.json() == info
    assert http.get(info["url"]).json() == info
    assert http.request("HEAD", info["url"]).status_code == 200
    got = http.get(f"{info['url']}/file")
    assert got.status_code == 200 and got.content == data
    assert got.headers["content-type"] == "model/gltf-binary"
    assert got.headers["etag"] == f'"{scene_id}"'
    head = http.request("HEAD", f"{info['url']}/file")
    assert head.status_code == 200 and head.headers["content-length"] == str(len(data))
    cached = http.get(f"{info['url']}/file", headers={"If-None-Match": f'"{scene_id}"'})
    assert cached.status_code == 304 and cached.content == b""
    part = http.get(f"{info['url']}/file", headers={"Range": "bytes=0-3"})
    assert part.status_code == 206 and part.content == b"glTF"
    assert http.request("DELETE", info["url"]).status_code == 204
    assert_problem(http.get(info["url"]), 404, "scene-not-found")
    assert http.request("HEAD", info["url"]).status_code == 404
    assert_problem(http.get(f"{info['url']}/file"), 404, "scene-not-found")
    assert_problem(http.request("DELETE", info["url"]), 404, "scene-not-found")
    assert upload(http, data).status_code == 201  # stored anew


def test_a_self_contained_gltf_json_is_stored_with_its_media_type(http: AsgiClient) -> None:
    data = emissive_quad((0.0, 0.0, 1.0)).gltf()
    response = upload(http, data, GLTF)
    assert response.status_code == 201, response.text
    info = response.json()
    assert info["media_type"] == "model/gltf+json" and info["triangles"] == 2
    got = http.get(f"{info['url']}/file")
    assert got.content == data and got.headers["content-type"] == "model/gltf+json"


@pytest.mark.parametrize(
    ("asset", "triangles", "extension"),
    [
        ("BoxVertexColors/BoxVertexColors.glb", 12, None),
        ("Duck-Draco/Duck.gltf", 4212, "KHR_draco_mesh_compression"),
        ("TextureCoordinateTest/TextureCoordinateTest.gltf", 10, None),
        ("BoxMeshopt/BoxMeshopt.glb", 12, "EXT_meshopt_compression"),
        ("DamagedHelmet/DamagedHelmet.glb", 15452, None),
        ("Fox/Fox.glb", 576, None),
    ],
)
def test_sample_assets_upload(
    http: AsgiClient, asset: str, triangles: int, extension: str | None
) -> None:
    found = load_scene_file(SHARED / asset)  # a .gltf is packed as the CLI packs it
    response = upload(http, found.data, {"Content-Type": found.media_type})
    assert response.status_code in (200, 201), response.text
    info = response.json()
    assert info["id"] == found.scene_id and info["triangles"] == triangles
    if extension is not None:
        assert extension in info["extensions_used"]
    if asset.startswith("Fox"):  # skinned: rendered in the bind pose, and told so
        assert any("skin" in w.lower() for w in info["warnings"]), info["warnings"]


def test_a_gltf_naming_files_beside_it_is_refused_naming_the_uri(http: AsgiClient) -> None:
    raw = (SHARED / "TextureCoordinateTest" / "TextureCoordinateTest.gltf").read_bytes()
    body = assert_problem(upload(http, raw, GLTF), 422, "invalid-scene", "buffers[0].uri")
    assert "external" in body["detail"]


def test_a_basisu_only_sample_uploads_with_its_ktx2_textures(http: AsgiClient) -> None:
    found = load_scene_file(SHARED / "StainedGlassLamp-KTX-BasisU" / "StainedGlassLamp.gltf")
    response = upload(http, found.data, GLTF)
    assert response.status_code in (200, 201), response.text
    info = response.json()
    assert info["triangles"] == 35_132 and "KHR_texture_basisu" in info["extensions_used"]
    assert not [w for w in info["warnings"] if "basisu" in w.lower()], info["warnings"]


def test_hostile_ktx2_textures_are_a_422_naming_the_image(http: AsgiClient) -> None:
    good = quadrant_ktx2("etc1s")
    rng = random.Random(21)
    bodies = [good[:n] for n in (1, 12, 60, 79, 80, 120, len(good) - 1)]
    for _ in range(20):
        flipped = bytearray(good)
        for _ in range(rng.randint(1, 6)):
            flipped[rng.randrange(len(flipped))] = rng.randrange(256)
        bodies.append(bytes(flipped))
    refused = 0
    for ktx2 in bodies:
        response = upload(http, basisu_quad(ktx2).glb())
        assert response.status_code < 500, (ktx2[:32], response.text)
        if response.status_code >= 400:
            body = assert_problem(response, 422, "invalid-scene")
            assert body["errors"][0]["field"] == "images[0]", body
            refused += 1
    assert refused >= 7  # every truncation, at least
    assert http.get("/healthz").status_code == 200


def _bad_files() -> list[tuple[str, bytes, str]]:
    def quad() -> GltfBuilder:
        return emissive_quad()

    cases = []
    b = quad()
    b.doc["accessors"][0]["count"] = 10**6
    cases.append(("accessor past its bufferView", b.glb(), "accessors[0]"))
    b = quad()
    b.use_extension("EXT_unknown_thing", required=True)
    cases.append(("unknown required extension", b.glb(), "extensionsRequired[0]"))
    b = quad()
    b.doc["nodes"][0]["children"] = [0]
    cases.append(("node cycle", b.glb(), "nodes"))
    doc = json.loads(quad().gltf())
    doc["buffers"][0]["uri"] = "https://example.org/x.bin"
    cases.append(("http buffer", json.dumps(doc).encode(), "buffers[0].uri"))
    doc["buffers"][0]["uri"] = "file:///etc/passwd"
    cases.append(("file: buffer", json.dumps(doc).encode(), "buffers[0].uri"))
    cases.append(("truncated GLB", quad().glb()[:40], "glb"))
    return cases


@pytest.mark.parametrize(("what", "data", "field"), _bad_files(), ids=lambda v: str(v)[:30])
def test_a_bad_file_is_a_422_naming_its_json_path(
    http: AsgiClient, what: str, data: bytes, field: str
) -> None:
    headers = GLB if data[:4] == b"glTF" else GLTF
    body = assert_problem(upload(http, data, headers), 422, "invalid-scene")
    assert body["errors"][0]["field"].startswith(field), (what, body)
    assert body["detail"].startswith(body["errors"][0]["field"])


def test_the_media_type_must_name_gltf_and_match_the_bytes(http: AsgiClient) -> None:
    data = emissive_quad().glb()
    assert_problem(
        upload(http, data, {"Content-Type": "application/octet-stream"}),
        415,
        "unsupported-media-type",
    )
    assert_problem(upload(http, data, GLTF), 422, "invalid-scene", "body")
    assert_problem(upload(http, emissive_quad().gltf(), GLB), 422, "invalid-scene", "body")


def test_no_broken_upload_gets_a_5xx_and_the_service_stays_healthy(http: AsgiClient) -> None:
    good = emissive_quad((0.5, 0.5, 0.0)).glb()
    rng = random.Random(9)
    bodies = [good[:n] for n in range(0, len(good), max(1, len(good) // 23))]
    for _ in range(25):
        flipped = bytearray(good)
        for _ in range(rng.randint(1, 8)):
            flipped[rng.randrange(len(flipped))] = rng.randrange(256)
        bodies.append(bytes(flipped))
    bodies += [b"glTF" + b"\xff" * 64, b"glTF\x02\x00\x00\x00" + b"\x00" * 16, b"\x00" * 100]
    for body in bodies:
        response = upload(http, body)
        assert response.status_code < 500, (body[:32], response.text)
        if response.status_code >= 400:
            assert response.headers["content-type"].startswith("application/problem+json")
    for text in (b"{", b'{"asset": 1}', b"[" * 100_000, b'{"asset": {"version": "2.0"}}' * 3):
        assert upload(http, text, GLTF).status_code < 500
    assert http.get("/healthz").status_code == 200
    assert upload(http, good).status_code in (200, 201)


async def _chunks(total: int, chunk: int = 64 << 10) -> AsyncIterator[bytes]:
    sent = 0
    while sent < total:
        yield b"glTF" + b"\0" * (chunk - 4)
        sent += chunk


def test_an_upload_past_the_limit_is_a_413_while_it_streams(tmp_path: Path) -> None:
    with asgi_app(tmp_path, workers=1, max_scene_bytes=256 << 10) as (app, http):
        streamed = http.post("/scenes", content=_chunks(4 << 20), headers=GLB)
        assert_problem(streamed, 413, "scene-too-large")
        declared = upload(http, b"glTF" + b"\0" * (300 << 10))
        assert_problem(declared, 413, "scene-too-large")
        assert list((tmp_path / "data" / "scenes" / "tmp").iterdir()) == []
        assert http.get("/healthz").status_code == 200
        assert upload(http, emissive_quad().glb()).status_code == 201


def test_requests_naming_an_unknown_or_malformed_scene_are_422(http: AsgiClient) -> None:
    unknown = "ab" * 32
    for body in (dark(unknown), dark({"id": unknown, "scene": None})):  # type: ignore[arg-type]
        detail = assert_problem(
            http.post("/cubemap", json=body), 422, "invalid-request", "scene.gltf"
        )
        assert "upload it with POST /scenes" in detail["detail"]
    batch = {"scene": {"gltf": unknown}, "probes": [{"position": [0, 0, 0]}]}
    assert_problem(http.post("/batches", json=batch), 422, "invalid-request", "scene.gltf")
    bad = assert_problem(http.post("/cubemap", json=dark("xyz")), 422, "invalid-request")
    assert bad["errors"][0]["field"].startswith("scene.gltf")
    stored = upload(http, emissive_quad().glb()).json()["id"]
    out_of_range = dark({"id": stored, "scene": 3})  # type: ignore[arg-type]
    assert_problem(
        http.post("/cubemap", json=out_of_range), 422, "invalid-request", "scene.gltf.scene"
    )


def test_the_triangle_limit_counts_the_file_and_the_request(http: AsgiClient) -> None:
    duck = load_scene_file(SHARED / "Duck-Draco" / "Duck.gltf")
    scene_id = upload(http, duck.data, GLTF).json()["id"]
    sphere = {"type": "sphere", "center": [0, 0, -5], "segments": [256, 64]}  # 32256 triangles
    small = {"type": "sphere", "center": [0, 0, 5], "segments": [64, 32]}  # 3968
    body = assert_problem(
        http.post("/cubemap", json=dark(scene_id, objects=[sphere, small])),
        422,
        "invalid-request",
        "scene.gltf",
    )
    assert f"at most {MAX_TRIANGLES}" in body["detail"] and "4212 in the file" in body["detail"]
    ok = http.post("/cubemap", json=dark(scene_id, objects=[sphere]))  # 36468 in all
    assert ok.status_code == 200, ok.text


def _face(png: bytes, index: int, n: int) -> np.ndarray:
    """Face `index` (+X -X +Y -Y +Z -Z) of a cross-horizontal PNG."""
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))
    col, row = {0: (2, 1), 1: (0, 1), 2: (1, 0), 3: (1, 2), 4: (1, 1), 5: (3, 1)}[index]
    return img[row * n : (row + 1) * n, col * n : (col + 1) * n]


def test_an_uploaded_scene_renders_and_is_cached(http: AsgiClient) -> None:
    scene_id = upload(http, emissive_quad((1.0, 0.0, 0.0)).glb()).json()["id"]
    first = http.post("/cubemap", json=dark(scene_id))
    assert first.status_code == 200, first.text
    assert first.headers["content-type"] == "image/png" and first.headers["x-cache"] == "miss"
    minus_z = _face(first.content, 5, 16)
    assert tuple(minus_z[8, 8]) == (255, 0, 0, 255)  # the quad fills the view toward -Z
    assert tuple(_face(first.content, 4, 16)[8, 8][:3]) == (0, 0, 0)  # +Z: black sky
    second = http.post("/cubemap", json=dark(scene_id))
    assert second.headers["x-cache"] == "hit" and second.content == first.content
    assert second.headers["etag"] == first.headers["etag"]


def test_the_key_is_the_same_on_every_server_and_changes_with_the_file(
    http: AsgiClient, tmp_path: Path
) -> None:
    red, green = emissive_quad((1.0, 0.0, 0.0)).glb(), emissive_quad((0.0, 1.0, 0.0)).glb()
    here_red = upload(http, red).json()["id"]
    here_green = upload(http, green).json()["id"]
    key_red = http.post("/cubemap", json=dark(here_red)).headers["etag"]
    key_green = http.post("/cubemap", json=dark(here_green)).headers["etag"]
    assert key_red != key_green
    with asgi_app(tmp_path, workers=1) as (_, other):
        there = upload(other, red).json()["id"]
        assert there == here_red
        response = other.post("/cubemap", json=dark(there))
        assert response.headers["etag"] == key_red
        assert response.headers["x-cache"] == "miss"  # rendered there, the same key


def test_uploads_and_deletes_need_the_key_reads_do_not(tmp_path: Path) -> None:
    key = "scene-test-key-1"
    auth = {"Authorization": f"Bearer {key}"}
    with asgi_app(tmp_path, workers=1, api_keys=key) as (_, http):
        data = emissive_quad((0.3, 0.3, 0.3)).glb()
        assert_problem(upload(http, data), 401, "unauthorized")
        stored = upload(http, data, {**GLB, **auth})
        assert stored.status_code == 201, stored.text
        url = stored.json()["url"]
        assert http.get(url).status_code == 200
        assert http.get(f"{url}/file").content == data
        assert_problem(http.request("DELETE", url), 401, "unauthorized")
        metrics = http.get("/metrics").text
        assert "cubeprobe_scenes_stored 1.0" in metrics
        assert http.request("DELETE", url, headers=auth).status_code == 204


def test_an_unusable_data_directory_refuses_uploads_but_renders_go_on(tmp_path: Path) -> None:
    blocker = tmp_path / "not-a-directory"  # nobody, root included, can create below a file
    blocker.write_text("x")
    with asgi_app(tmp_path, workers=1, data_dir=blocker / "data") as (_, http):
        assert http.post("/cubemap", json={"size": 8}).status_code == 200
        assert_problem(upload(http, emissive_quad().glb()), 503, "scenes-unavailable")
        assert_problem(
            http.post("/cubemap", json=dark("ab" * 32)), 422, "invalid-request", "scene.gltf"
        )


def test_a_validation_past_its_deadline_is_a_422_and_the_validator_is_replaced(
    tmp_path: Path,
) -> None:
    # DamagedHelmet's textures take the importer most of a second to read: past 0.2 s.
    helmet = (SHARED / "DamagedHelmet" / "DamagedHelmet.glb").read_bytes()
    with asgi_app(tmp_path, workers=1, scene_validate_timeout_s=0.2) as (app, http):
        for _ in range(2):
            body = assert_problem(upload(http, helmet), 422, "invalid-scene", "body")
            assert "longer than 0.2 s" in body["detail"]
        assert http.get("/healthz").status_code == 200
        assert list((tmp_path / "data" / "scenes" / "tmp").iterdir()) == []


def test_an_uploaded_sample_renders_where_its_bounds_say(http: AsgiClient) -> None:
    data = (SHARED / "DamagedHelmet" / "DamagedHelmet.glb").read_bytes()
    info = upload(http, data).json()
    low, high = np.array(info["bounds"]["min"]), np.array(info["bounds"]["max"])
    centre = (low + high) / 2
    # From 3 m in front (+Z) of the centre, the helmet fills the middle of the -Z face.
    position = [float(centre[0]), float(centre[1]), float(high[2] + 3.0)]
    body = {**dark(info["id"], ambient=[0.5, 0.5, 0.5]), "size": 32, "position": position}
    response = http.post("/cubemap", json=body)
    assert response.status_code == 200, response.text
    minus_z, plus_z = _face(response.content, 5, 32), _face(response.content, 4, 32)
    assert minus_z[12:20, 12:20, :3].max() > 20  # lit helmet, not the black sky
    assert plus_z[..., :3].max() == 0  # behind the probe: only the black sky


def test_the_same_new_file_uploaded_twice_at_once_is_stored_once(http: AsgiClient) -> None:
    from concurrent.futures import ThreadPoolExecutor

    data = emissive_quad((0.7, 0.1, 0.9)).glb()
    with ThreadPoolExecutor(2) as pool:
        answers = list(pool.map(lambda _: upload(http, data), range(2)))
    assert sorted(a.status_code for a in answers) == [200, 201]
    assert answers[0].json() == answers[1].json()
    assert http.get(f"/scenes/{answers[0].json()['id']}/file").content == data


def test_costly_files_are_refused_at_upload_naming_the_limit(http: AsgiClient) -> None:
    """Issue 23: small files that would cost a worker a minute, refused with the default
    limits before anything of them is built (the importer's tests check the counting)."""
    for name, data in costly_files().items():
        body = assert_problem(upload(http, data), 422, "invalid-scene", "scenes[0]")
        assert "MAX_DRAW_ITEMS" in body["detail"], (name, body)


def test_a_variant_is_checked_against_the_file_and_keyed(http: AsgiClient) -> None:
    from tests.gltf.test_variants import NAMES, lamp

    info = upload(http, lamp()[0].glb()).json()
    assert info["variants"] == NAMES
    scene_id = info["id"]
    unknown = dark({"id": scene_id, "variant": "noon"})  # type: ignore[arg-type]
    body = assert_problem(
        http.post("/cubemap", json=unknown), 422, "invalid-request", "scene.gltf.variant"
    )
    assert all(name in body["detail"] for name in NAMES), body
    batch = {
        "scene": {"gltf": {"id": scene_id, "variant": "noon"}},
        "probes": [{"position": [0, 0, 0]}],
    }
    assert_problem(http.post("/batches", json=batch), 422, "invalid-request", "scene.gltf.variant")
    plain = upload(http, emissive_quad().glb()).json()["id"]
    none = dark({"id": plain, "variant": "midnight"})  # type: ignore[arg-type]
    body = assert_problem(
        http.post("/cubemap", json=none), 422, "invalid-request", "scene.gltf.variant"
    )
    assert "no KHR_materials_variants" in body["detail"]
    default = http.post("/cubemap", json=dark(scene_id))
    midnight: Any = {"id": scene_id, "variant": "midnight"}
    named = http.post("/cubemap", json=dark(midnight))
    explicit_none = http.post("/cubemap", json=dark({"id": scene_id, "variant": None}))  # type: ignore[arg-type]
    assert default.status_code == named.status_code == 200, named.text
    assert named.headers["etag"] != default.headers["etag"]
    assert explicit_none.headers["etag"] == default.headers["etag"]
    assert not np.array_equal(_face(named.content, 5, 16), _face(default.content, 5, 16))
