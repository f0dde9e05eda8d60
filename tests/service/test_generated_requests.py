"""Issue 13, item 2: whole requests drawn from the model's own JSON schema (its bounds, so
extreme but finite floats included), rendered at tiny sizes: never a 5xx, and a batch of the
same request is accepted exactly when POST /cubemap renders it."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from renderer.request import RenderRequest

from .conftest import AsgiClient, asgi_app


@pytest.fixture(scope="module")
def asgi(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AsgiClient]:
    with asgi_app(tmp_path_factory.mktemp("generated"), max_size=64) as (_, client):
        yield client


def _schema() -> dict[str, Any]:
    schema = RenderRequest.model_json_schema()
    # The stored-glTF reference needs an uploaded file (another route); leave it out.
    schema["$defs"]["Scene"]["properties"].pop("gltf", None)
    return schema


# A small JSON Schema -> strategy walker (hypothesis-jsonschema does not run on this
# Hypothesis): every keyword the model's schema uses, numbers drawn over their full bounds.
MAX_LIST = 3


def from_schema(node: dict[str, Any], defs: dict[str, Any]) -> st.SearchStrategy[Any]:
    if "$ref" in node:
        return st.deferred(lambda: from_schema(defs[node["$ref"].rsplit("/", 1)[1]], defs))
    for key in ("oneOf", "anyOf"):
        if key in node:
            return st.one_of([from_schema(sub, defs) for sub in node[key]])
    if "const" in node:
        return st.just(node["const"])
    if "enum" in node:
        return st.sampled_from(node["enum"])
    kind = node.get("type")
    if kind == "object":
        props = node.get("properties", {})
        required = set(node.get("required", ()))
        return st.fixed_dictionaries(
            {k: from_schema(v, defs) for k, v in props.items() if k in required},
            optional={k: from_schema(v, defs) for k, v in props.items() if k not in required},
        )
    if kind == "array":
        if "prefixItems" in node:
            return st.tuples(*(from_schema(sub, defs) for sub in node["prefixItems"])).map(list)
        low = node.get("minItems", 0)
        return st.lists(
            from_schema(node["items"], defs),
            min_size=low,
            max_size=max(low, min(node.get("maxItems", MAX_LIST), MAX_LIST)),
        )
    if kind == "number":
        return st.floats(
            node.get("minimum", node.get("exclusiveMinimum")),
            node.get("maximum", node.get("exclusiveMaximum")),
            exclude_min="exclusiveMinimum" in node,
            exclude_max="exclusiveMaximum" in node,
            allow_nan=False,
            allow_infinity=False,
        )
    if kind == "integer":
        low, high = node.get("minimum"), node.get("maximum")
        small = st.integers(low if low is not None else -8, high if high is not None else 8)
        return small | st.integers(low, high)  # mostly in reach (mesh indices), some huge
    if kind == "boolean":
        return st.booleans()
    if kind == "null":
        return st.none()
    if kind == "string":
        return st.from_regex(node["pattern"], fullmatch=True) if "pattern" in node else st.text()
    raise AssertionError(f"schema keyword not handled: {node}")


@st.composite
def tiny_requests(draw: st.DrawFn) -> dict[str, Any]:
    schema = _schema()
    req: dict[str, Any] = draw(from_schema(schema, schema["$defs"]))
    req["size"] = draw(st.integers(2, 4))  # tiny: the geometry and shading are what is drawn
    if "near" in req and "far" in req and draw(st.booleans()):
        # Most independent draws break far > near (a 422); order half of them so that more
        # requests reach the renderer.
        req["near"], req["far"] = sorted((req["near"], req["far"]))
    return req


@settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(req=tiny_requests())
def test_generated_requests_never_5xx_and_batches_agree(asgi: AsgiClient, req: dict) -> None:
    single = asgi.post("/cubemap", json=req)
    assert single.status_code in (200, 422), single.text
    fields = {k: v for k, v in req.items() if k not in ("scene", "position")}
    probe = {"position": req.get("position", [0, 0, 0])}
    batch = asgi.post(
        "/batches", json={"scene": req.get("scene", {}), "defaults": fields, "probes": [probe]}
    )
    assert batch.status_code == (202 if single.status_code == 200 else 422), (
        single.text,
        batch.text,
    )
