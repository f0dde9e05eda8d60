"""Issue 13, items 1-4, 7 and 8: inputs from an outside attack run that answered 500, and the
POST routes that disagreed. Over the ASGI transport, one app for the module."""

from __future__ import annotations

import io
import json
import re
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from .conftest import AsgiClient, asgi_app, unique_request

PROBLEM = "application/problem+json"
JSON = {"Content-Type": "application/json"}
GRID = {"min": [0, 1, 0], "max": [0, 1, 0], "count": [1, 1, 1]}


@pytest.fixture(scope="module")
def app_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, AsgiClient]]:
    with asgi_app(tmp_path_factory.mktemp("hardening"), max_size=64) as pair:
        yield pair


@pytest.fixture(scope="module")
def asgi(app_client: tuple[Any, AsgiClient]) -> AsgiClient:
    return app_client[1]


def _problem(response: Any, status: int) -> dict[str, Any]:
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM
    body: dict[str, Any] = response.json()
    return body


def _batch(asgi: AsgiClient) -> str:
    created = asgi.post("/batches", json={"scene": {}, "defaults": {"size": 4}, "grid": GRID})
    assert created.status_code == 202, created.text
    return str(created.json()["id"])


# 1 -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("offset", ["9223372036854775808", "9223372036854775807", "10" * 40])
def test_a_huge_batch_offset_is_422_naming_it(asgi: AsgiClient, offset: str) -> None:
    batch = _batch(asgi)
    problem = _problem(asgi.get(f"/batches/{batch}?offset={offset}"), 422)
    assert "offset" in problem["detail"]
    assert asgi.get(f"/batches/{batch}?offset=0").status_code == 200  # still serving


# 2 -----------------------------------------------------------------------------------------

POINT = {"type": "point", "position": [0, 3, 0]}


@pytest.mark.parametrize(
    ("field", "value", "where"),
    [
        ("range", 1e155, "scene.lights[0].range"),
        ("range", 1e-170, "scene.lights[0].range"),
        ("intensity", 1e300, "scene.lights[0].intensity"),
        ("position", [0, 1e300, 0], "scene.lights[0].position[1]"),
    ],
)
def test_extreme_finite_floats_are_422_on_cubemap_and_in_batches(
    asgi: AsgiClient, field: str, value: Any, where: str
) -> None:
    scene = {"lights": [{**POINT, field: value}]}
    problem = _problem(asgi.post("/cubemap", json={"size": 4, "scene": scene}), 422)
    assert where in problem["detail"]
    # The batch validator is the same one: the batch is refused, no item fails later.
    batch = {"scene": scene, "defaults": {"size": 4}, "grid": GRID}
    problem = _problem(asgi.post("/batches", json=batch), 422)
    assert where in problem["detail"]


def test_the_bounds_still_render(asgi: AsgiClient) -> None:
    scene = {
        "lights": [{**POINT, "range": 1e-6, "intensity": 1e6}, {**POINT, "range": 1e6}],
        "objects": [{"type": "sphere", "center": [0, 0, -1e6], "radius": 1e6}],
        "ambient": [1e6, 0, 0],
    }
    ok = asgi.post("/cubemap", json={"size": 2, "exposure": 1e-6, "scene": scene})
    assert ok.status_code == 200, ok.text


# 3 -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("length", [255, 256, 4096])
def test_a_long_static_name_is_404(asgi: AsgiClient, length: int) -> None:
    problem = _problem(asgi.get("/static/" + "a" * length), 404)
    assert problem["status"] == 404
    assert _problem(asgi.get("/static/js/" + "b" * length + ".js"), 404)


# 4 -----------------------------------------------------------------------------------------


def test_an_unwritable_batch_database_is_503_batches_unavailable(tmp_path: Any) -> None:
    with asgi_app(tmp_path, test_render_delay_s=0.5) as (app, client):
        batch = _batch(client)  # still running when the database turns read-only
        db = app.state.batches.db
        # Unwritable at run time (root ignores file modes): reopen the connection read-only,
        # on the database's own thread: closing it from here while the runner is in a
        # transaction on that thread crashes sqlite (a segfault in CI).
        def reopen_read_only() -> None:
            db._conn.close()
            db._conn = sqlite3.connect(
                f"file:{db.path}?mode=ro", uri=True, isolation_level=None, check_same_thread=False
            )

        db._pool.submit(reopen_read_only).result()
        body = {"scene": {}, "defaults": {"size": 4}, "grid": GRID}
        problem = _problem(client.post("/batches", json=body), 503)
        assert problem["type"] == "urn:cubeprobe:problem:batches-unavailable"
        cancel = client.request("DELETE", f"/batches/{batch}")
        assert _problem(cancel, 503)["type"] == "urn:cubeprobe:problem:batches-unavailable"
        assert client.get(f"/batches/{batch}").status_code == 200  # reads still work
        assert client.post("/cubemap", json={"size": 4}).status_code == 200


# 7 -----------------------------------------------------------------------------------------

_SMALL = json.dumps({"size": 4, "scene": {"objects": [{"type": "plane"}]}})
_BATCH = json.dumps({"scene": {"objects": [{"type": "plane"}]}, "grid": GRID})
ODD_BODIES = {
    "utf-8 bom": lambda text: b"\xef\xbb\xbf" + text.encode(),
    "utf-16": lambda text: text.encode("utf-16"),
    "utf-16-le no bom": lambda text: text.encode("utf-16-le"),
    "utf-32": lambda text: text.encode("utf-32"),
}


@pytest.mark.parametrize("kind", sorted(ODD_BODIES))
def test_bom_and_utf16_bodies_get_the_same_400_on_every_route(asgi: AsgiClient, kind: str) -> None:
    answers = []
    for path, text in (("/cubemap", _SMALL), ("/batches", _BATCH)):
        problem = _problem(asgi.post(path, content=ODD_BODIES[kind](text), headers=JSON), 400)
        assert problem["type"] == "urn:cubeprobe:problem:malformed-json"
        answers.append(problem["detail"])
    assert answers[0] == answers[1]


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_non_finite_literals_get_the_same_422_on_every_route(
    asgi: AsgiClient, literal: str
) -> None:
    cubemap = _problem(
        asgi.post("/cubemap", content=f'{{"size": 4, "exposure": {literal}}}', headers=JSON), 422
    )
    batch = _problem(
        asgi.post(
            "/batches",
            content=f'{{"scene": {{}}, "defaults": {{"exposure": {literal}}}, "grid": '
            + json.dumps(GRID)
            + "}",
            headers=JSON,
        ),
        422,
    )
    assert "exposure" in cubemap["detail"] and "defaults.exposure" in batch["detail"]
    assert cubemap["errors"][0]["message"] == batch["errors"][0]["message"]


# 8 -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def stored(asgi: AsgiClient) -> tuple[str, bytes]:
    r = asgi.post("/cubemap", json=unique_request(size=8))
    assert r.status_code == 200
    return r.headers["location"], r.content


@pytest.mark.parametrize(
    "header", ["bytes=--1", "bytes=+1-2", "bytes= 1-2x", "bytes=-+5", "bytes=1_0-20", "bytes=5-3"]
)
def test_malformed_ranges_are_ignored(
    asgi: AsgiClient, stored: tuple[str, bytes], header: str
) -> None:
    url, data = stored
    whole = asgi.get(url, headers={"Range": header})
    assert whole.status_code == 200 and whole.content == data


def test_a_5000_digit_start_is_past_the_end(asgi: AsgiClient, stored: tuple[str, bytes]) -> None:
    # RFC 9110 14.1.1: first-pos = 1*DIGIT, any length; it lies past the end: 416.
    url, data = stored
    problem = _problem(asgi.get(url, headers={"Range": "bytes=" + "9" * 5000 + "-"}), 416)
    assert problem["type"] == "urn:cubeprobe:problem:range-not-satisfiable"
    # A 5000-digit last-pos just means "to the end"; a long zero-padded start is a number.
    tail = asgi.get(url, headers={"Range": "bytes=3-" + "9" * 5000})
    assert tail.status_code == 206 and tail.content == data[3:]
    padded = asgi.get(url, headers={"Range": "bytes=" + "0" * 5000 + "2-4"})
    assert padded.status_code == 206 and padded.content == data[2:5]


# 13: one wording for every size error -------------------------------------------------------


@pytest.mark.parametrize(
    ("size", "seam", "message"),
    [
        (0, "none", "must be at least 1"),
        (-5, "fov", "must be at least 1"),
        (1, "fov", "must be at least 2 with seam 'fov'"),
        (65, "none", "must be at most 64"),
    ],
)
def test_size_errors_share_one_wording(
    asgi: AsgiClient, size: int, seam: str, message: str
) -> None:
    problem = _problem(asgi.post("/cubemap", json={"size": size, "seam": seam}), 422)
    assert [e["field"] for e in problem["errors"]] == ["size"]
    assert problem["errors"][0]["message"].startswith(message), problem


# 9: the OpenAPI document --------------------------------------------------------------------

SPEC = json.loads((Path(__file__).resolve().parents[2] / "openapi" / "openapi.json").read_text())


def test_authorization_is_a_bearer_scheme_optional_without_keys() -> None:
    assert SPEC["components"]["securitySchemes"]["ApiKey"] == {
        **SPEC["components"]["securitySchemes"]["ApiKey"],
        "type": "http",
        "scheme": "bearer",
    }
    for path, ops in SPEC["paths"].items():
        for method, op in ops.items():
            headers = [p["name"].lower() for p in op.get("parameters", []) if p["in"] == "header"]
            assert "authorization" not in headers, (method, path)
            if "security" in op:  # the committed document: a server without keys
                assert {} in op["security"] and {"ApiKey": []} in op["security"], (method, path)
    assert SPEC["paths"]["/cubemap"]["post"]["security"] == [{"ApiKey": []}, {}]


def test_a_server_with_keys_documents_them_as_required(tmp_path: Path) -> None:
    keys = {"api_keys": ["k" * 12], "protect_reads": True}
    with asgi_app(tmp_path, **keys) as (_, client):
        spec = client.get("/openapi.json").json()
    assert spec["paths"]["/cubemap"]["post"]["security"] == [{"ApiKey": []}]
    assert spec["paths"]["/cubemap/{key}.{ext}"]["get"]["security"] == [{"ApiKey": []}]


def test_the_size_bound_and_probes_grid_exclusivity_are_in_the_schema(asgi: AsgiClient) -> None:
    size = SPEC["components"]["schemas"]["RenderRequest"]["properties"]["size"]
    assert (size["minimum"], size["maximum"]) == (1, 2048) and "CUBEPROBE_MAX_SIZE" in size[
        "description"
    ]
    live = asgi.get("/openapi.json").json()  # this app has max_size=64
    assert live["components"]["schemas"]["RenderRequest"]["properties"]["size"]["maximum"] == 64
    body = SPEC["paths"]["/batches"]["post"]["requestBody"]["content"]["application/json"]
    assert body["schema"]["oneOf"] == [{"required": ["probes"]}, {"required": ["grid"]}]


def test_405_lists_every_method_of_the_path(asgi: AsgiClient) -> None:
    r = asgi.request("OPTIONS", f"/batches/{'0' * 32}")
    assert r.status_code == 405 and r.headers["allow"] == "DELETE, GET"


def test_booleans_are_json_booleans(asgi: AsgiClient) -> None:
    problem = _problem(asgi.post("/cubemap", json={"format": "ktx2", "mipmaps": 1}), 422)
    assert problem["errors"][0]["field"] == "mipmaps"


# Issue 23: no Python object addresses in problem details -----------------------------------

ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")


def _garbage_image_glb() -> bytes:
    from tests.gltf.builder import GltfBuilder, quad_arrays

    b = GltfBuilder()
    pos, uv, idx = quad_arrays()
    tex = b.add_texture(b.add_image(b"\x89PNG\r\n\x1a\n" + b"\0" * 64), b.add_sampler())
    mat = b.add_material(base_color_texture=b.tex(tex))
    b.add_node(mesh=b.add_mesh([b.primitive(pos, idx, uv0=uv, material=mat)]))
    return b.glb()


def test_an_undecodable_texture_is_named_without_an_address(asgi: AsgiClient) -> None:
    r = asgi.post(
        "/scenes", content=_garbage_image_glb(), headers={"Content-Type": "model/gltf-binary"}
    )
    body = _problem(r, 422)
    assert body["errors"][0]["field"] == "images[0]", body
    assert not ADDRESS.search(r.text), r.text


def test_an_object_repr_in_any_message_loses_its_address(
    app_client: tuple[Any, AsgiClient],
) -> None:
    from renderer.gltf.model import GltfError

    app, asgi = app_client

    async def fails() -> None:  # a library message holding a repr, as Pillow's did
        raise GltfError("images[3]", f"cannot identify image file {io.BytesIO()}")

    app.add_api_route("/test-only/raises-a-repr", fails, methods=["GET"])
    r = asgi.get("/test-only/raises-a-repr")
    body = _problem(r, 422)
    assert "<_io.BytesIO object>" in body["detail"] and not ADDRESS.search(r.text), r.text
