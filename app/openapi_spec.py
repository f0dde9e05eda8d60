"""The OpenAPI document: FastAPI's, plus the request body schema (the route reads the body
itself, to enforce the byte limit while reading), problem+json responses and examples
(defaults) for fields the renderer's models leave without one. `cubeprobe openapi` writes it to
openapi/openapi.json; tests fail when the two drift."""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from pydantic.json_schema import models_json_schema

from renderer.demo import demo_request
from renderer.limits import RenderLimits
from renderer.request import RenderRequest

from .http.auth import ApiKeys
from .models import Problem

BEARER = "ApiKey"  # auth.bearer_scheme's scheme_name
READ_OPERATIONS = ("getCubemap", "headCubemap")

PROBLEM_TYPE = "application/problem+json"
_REF = "#/components/schemas/{model}"

TAGS = [
    {"name": "cubemap", "description": "Render probes and fetch stored results."},
    {"name": "scenes", "description": "Upload glTF 2.0 scenes that requests name by id."},
    {"name": "operations", "description": "Liveness, readiness and metrics."},
]

_STATUS_TEXT = {
    400: "Malformed JSON.",
    401: "Missing or wrong API key (only when the server has API keys).",
    404: "No stored result for this key.",
    408: "The body did not arrive within CUBEPROBE_BODY_TIMEOUT_S.",
    409: "The scene is used by an unfinished batch.",
    413: "Request body larger than CUBEPROBE_MAX_BODY_BYTES (uploads: _MAX_SCENE_BYTES).",
    415: "Body not sent as application/json (uploads: model/gltf-binary or +json).",
    416: "Range outside the file.",
    422: "Invalid request; `detail` and `errors` name the offending fields.",
    500: "The renderer failed on this request.",
    503: "Queue full, too many request bytes at once, worker died or no renderer; see Retry-After.",
    504: "The render passed CUBEPROBE_RENDER_DEADLINE_S.",
}


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    schema = {"$ref": _REF.format(model="Problem")}
    return {
        status: {"description": _STATUS_TEXT[status], "content": {PROBLEM_TYPE: {"schema": schema}}}
        for status in statuses
    }


def binary_responses(media_types: Iterable[str]) -> dict[str, Any]:
    """The file formats as bytes; the one JSON result (format 'sh') as a JSON object."""
    binary = {"type": "string", "format": "binary"}
    return {
        m: {"schema": {"type": "object"} if m == "application/json" else binary}
        for m in media_types
    }


def request_body_spec() -> dict[str, Any]:
    return {
        "requestBody": {
            "required": True,
            "description": "The render request (limits: CUBEPROBE_MAX_SIZE, _MAX_OBJECTS, "
            "_MAX_TRIANGLES, _MAX_LIGHTS, _MAX_BODY_BYTES, _MAX_OUTPUT_BYTES).",
            "content": {
                "application/json": {
                    "schema": {"$ref": _REF.format(model="RenderRequest")},
                    "examples": {
                        "small": {
                            "summary": "A 64-texel probe of one sphere",
                            "value": {
                                "size": 64,
                                "scene": {"objects": [{"type": "sphere", "center": [0, 0, -3]}]},
                            },
                        },
                        "demo": {"summary": "The demo probe", "value": demo_request()},
                    },
                }
            },
        }
    }


def _fill_examples(schemas: dict[str, Any]) -> None:
    for schema in schemas.values():
        for prop in schema.get("properties", {}).values():
            if "examples" in prop or "example" in prop:
                continue
            if "default" in prop:
                prop["examples"] = [prop["default"]]


def build_openapi(app: FastAPI) -> dict[str, Any]:
    if app.openapi_schema:
        return app.openapi_schema
    spec = get_openapi(
        title=app.title,
        version=app.version,
        description=app.description,
        routes=app.routes,
        tags=TAGS,
    )
    _, defs = models_json_schema(
        [(RenderRequest, "validation"), (Problem, "serialization")], ref_template=_REF
    )
    schemas = spec.setdefault("components", {}).setdefault("schemas", {})
    for name, schema in defs["$defs"].items():
        schemas.setdefault(name, schema)
    _fill_examples(schemas)
    _apply_limits(schemas, app.state.ctx.limits)
    _apply_security(spec, app.state.ctx.api_keys)
    app.openapi_schema = spec
    return app.openapi_schema


def _apply_limits(schemas: dict[str, Any], limits: RenderLimits) -> None:
    """State this server's limits where a schema can: the size bound and the list lengths
    (the committed document, built with the defaults, states the default limits)."""
    schemas["RenderRequest"]["properties"]["size"]["maximum"] = limits.max_size
    scene = schemas["Scene"]["properties"]
    scene["objects"]["maxItems"] = limits.max_objects
    scene["lights"]["maxItems"] = limits.max_lights


def _apply_security(spec: dict[str, Any], keys: ApiKeys) -> None:
    """The bearer scheme is required only where this server checks it: without API keys
    every operation also lists the empty requirement `{}` (no credentials needed); reads of
    stored results need it only with CUBEPROBE_PROTECT_READS."""
    for ops in spec["paths"].values():
        for op in ops.values():
            if op.get("operationId") in READ_OPERATIONS and keys.protect_reads:
                op["security"] = [{BEARER: []}]
            elif "security" in op and not keys.enabled:
                op["security"] = [{BEARER: []}, {}]


def spec_text(app: FastAPI) -> str:
    """The committed form: stable key order, two-space indent, final newline."""
    return json.dumps(build_openapi(app), indent=2, ensure_ascii=False) + "\n"
