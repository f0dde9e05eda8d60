"""Security headers, CSP on HTML, the CORS allowlist, and that no request field can name a file
or a network address."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.responses import HTMLResponse

from app.http.security_headers import CSP
from renderer.request import RenderRequest

from .conftest import AsgiClient, asgi_app, unique_request


@pytest.fixture(scope="module")
def cors(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AsgiClient]:
    tmp = tmp_path_factory.mktemp("cors")
    with asgi_app(tmp, cors_origins=["https://probes.example.org"]) as (app, client):

        async def page() -> HTMLResponse:
            return HTMLResponse("<!doctype html><title>preview</title>")

        app.add_api_route("/test-page", page, include_in_schema=False)
        yield client


def test_security_headers_on_every_response(cors: AsgiClient) -> None:
    for r in [
        cors.get("/healthz"),
        cors.get("/metrics"),
        cors.get("/openapi.json"),
        cors.post("/cubemap", json={"size": 0}),
        cors.get("/missing"),
        cors.post("/cubemap", json=unique_request(size=8)),
    ]:
        assert r.headers["x-content-type-options"] == "nosniff", r.request.url
        assert r.headers["referrer-policy"] == "no-referrer"
        assert "content-security-policy" not in r.headers  # CSP is for HTML


def test_html_gets_a_strict_csp(cors: AsgiClient) -> None:
    r = cors.get("/test-page")
    assert r.headers["content-type"].startswith("text/html")
    csp = r.headers["content-security-policy"]
    assert csp == CSP
    assert "default-src 'none'" in csp and "frame-ancestors 'none'" in csp
    assert "unsafe-inline" not in csp and "unsafe-eval" not in csp and "*" not in csp


def test_cors_allowlist(cors: AsgiClient) -> None:
    allowed = {"Origin": "https://probes.example.org"}
    r = cors.get("/healthz", headers=allowed)
    assert r.headers["access-control-allow-origin"] == "https://probes.example.org"
    other = cors.get("/healthz", headers={"Origin": "https://evil.example.com"})
    assert "access-control-allow-origin" not in other.headers
    preflight = cors.request(
        "OPTIONS",
        "/cubemap",
        headers={
            **allowed,
            "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "content-type, authorization",
        },
    )
    assert preflight.status_code == 200
    assert "POST" in preflight.headers["access-control-allow-methods"]
    exposed = cors.post("/cubemap", json=unique_request(size=8), headers=allowed)
    assert "etag" in exposed.headers["access-control-expose-headers"].lower()
    # a hot stored result (served by the fast read path otherwise) still gets CORS headers
    stored = cors.get(exposed.headers["location"], headers=allowed)
    assert stored.status_code == 200
    assert stored.headers["access-control-allow-origin"] == "https://probes.example.org"
    cancel = cors.request(
        "OPTIONS",
        "/batches/" + "0" * 32,
        headers={**allowed, "Access-Control-Request-Method": "DELETE"},
    )
    assert "DELETE" in cancel.headers["access-control-allow-methods"]


def test_default_is_same_origin_only(tmp_path: Path) -> None:
    with asgi_app(tmp_path) as (_, client):
        r = client.get("/healthz", headers={"Origin": "https://probes.example.org"})
        assert "access-control-allow-origin" not in r.headers
        pre = client.request(
            "OPTIONS",
            "/cubemap",
            headers={"Origin": "https://x.example", "Access-Control-Request-Method": "POST"},
        )
        assert pre.status_code == 405


def _string_fields(
    schema: dict[str, Any], defs: dict[str, Any], path: str = ""
) -> Iterator[tuple[str, Any]]:
    if "$ref" in schema:
        yield from _string_fields(defs[schema["$ref"].rsplit("/", 1)[1]], defs, path)
        return
    if schema.get("type") == "string":
        yield path, schema
    for key in ("anyOf", "oneOf", "allOf", "prefixItems"):
        for sub in schema.get(key, []):
            yield from _string_fields(sub, defs, path)
    if isinstance(schema.get("items"), dict):
        yield from _string_fields(schema["items"], defs, path + "[]")
    for name, sub in schema.get("properties", {}).items():
        yield from _string_fields(sub, defs, f"{path}.{name}")


def test_no_request_field_can_name_a_file_or_a_host() -> None:
    # Every string in a render request is one of a fixed set of words, or a scene or image
    # id of 64 hex digits (which the scene or image store maps to its own file): no path,
    # URL or host can be expressed, so nothing in a request can make the server open one.
    from renderer.request import IMAGE_ID_PATTERN, SCENE_ID_PATTERN

    schema = RenderRequest.model_json_schema()
    fields = list(_string_fields(schema, schema.get("$defs", {})))
    assert fields, "the walk found no strings at all"
    for path, spec in fields:
        if path == ".scene.gltf.id":
            assert spec.get("pattern") == SCENE_ID_PATTERN == r"^[0-9a-f]{64}$", spec
            continue
        if path == ".scene.background.image":  # an uploaded image's id (the image store)
            assert spec.get("pattern") == IMAGE_ID_PATTERN == r"^[0-9a-f]{64}$", spec
            continue
        if path == ".scene.gltf.variant":  # a KHR_materials_variants name: only ever
            # compared with the names in the uploaded file's JSON, never used to open anything
            assert spec.get("maxLength") == 256, spec
            continue
        if path in (".scene.lights[].name", ".scene.background.sun_light"):  # a light's name,
            # and the sky's sun naming one: only compared with the request's own light names
            assert spec.get("maxLength") == 64, spec
            continue
        assert "enum" in spec or "const" in spec, f"{path} is a free-form string"
