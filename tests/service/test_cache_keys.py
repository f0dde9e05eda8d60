"""What it must show, 2: canonical keys.

Requests that mean the same thing (key order, 1 vs 1.0, an omitted default) share a key, over
HTTP too; hypothesis shows that distinct requests never do.
"""

from __future__ import annotations

import json
import random
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import renderer.cache_key as cache_key_module
from renderer.cache_key import cache_key, canonical_json
from renderer.request import RenderRequest
from renderer.validate import validate_request

from .conftest import LiveServer, unique_request


def key_of(data: dict[str, Any]) -> str:
    return cache_key(validate_request(data))


def test_equivalent_requests_share_a_key_over_http(server: LiveServer) -> None:
    base = unique_request(size=32)
    exposure = base["exposure"]
    sphere = {"type": "sphere", "center": [0, 0, -3], "radius": 1}
    a = {"size": 32, "exposure": exposure, "scene": {"objects": [sphere]}}
    b = {  # other key order, floats for ints, defaults spelled out
        "scene": {
            "objects": [
                {"radius": 1.0, "center": [0.0, 0.0, -3.0], "type": "sphere", "segments": [32, 16]}
            ],
            "lights": [],
            "background": {"type": "color"},
        },
        "exposure": exposure,
        "seam": "fov",
        "format": "png",
        "size": 32.0,
        "position": [0, 0, 0],
    }
    with server.client() as http:
        first = http.post("/cubemap", json=a)
        second = http.post(
            "/cubemap", content=json.dumps(b), headers={"Content-Type": "application/json"}
        )
    assert first.status_code == second.status_code == 200
    assert first.headers["x-cache"] == "miss"
    assert second.headers["x-cache"] == "hit"
    assert first.headers["etag"] == second.headers["etag"]
    assert first.content == second.content


def test_negative_zero_and_key_order_fold() -> None:
    a = {"position": [0.0, 1.0, -0.0], "scene": {"ambient": [0.1, 0.1, 0.1]}}
    b = {"scene": {"ambient": [0.1, 0.1, 0.1]}, "position": [-0.0, 1, 0]}
    assert key_of(a) == key_of(b)


def test_conventions_version_is_part_of_the_key(monkeypatch: Any) -> None:
    req = validate_request({"size": 8})
    before = cache_key(req)
    monkeypatch.setattr(cache_key_module, "CONVENTIONS_VERSION", "cubeprobe-conventions/999")
    assert cache_key(req) != before


def test_scene_id_and_its_fields_are_part_of_the_key() -> None:
    a, b = "ab" * 32, "cd" * 32
    keys = [
        key_of({}),
        key_of({"scene": {"gltf": a}}),
        key_of({"scene": {"gltf": b}}),
        key_of({"scene": {"gltf": {"id": a, "scene": 1}}}),
        key_of({"scene": {"gltf": {"id": a, "lights": False}}}),
        key_of({"scene": {"gltf": {"id": a, "shadows": False}}}),
    ]
    assert len(set(keys)) == len(keys)  # two files (or two views of one) never share a key
    spelled_out = {"id": a, "scene": None, "lights": True, "shadows": True}
    assert key_of({"scene": {"gltf": spelled_out}}) == keys[1]
    # No glTF: the canonical text has no gltf field, so keys from before glTF stay valid.
    assert '"gltf"' not in canonical_json(validate_request({}))


# -- generated requests -----------------------------------------------------------------

finite = st.floats(min_value=-100, max_value=100, allow_nan=False)
positive = st.floats(min_value=0.01, max_value=50, allow_nan=False)
unit = st.floats(min_value=0, max_value=1, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(list)
material = st.fixed_dictionaries(
    {},
    optional={"color": st.tuples(unit, unit, unit).map(list), "roughness": unit, "metallic": unit},
)
sphere = st.fixed_dictionaries(
    {"type": st.just("sphere"), "center": vec3},
    optional={
        "radius": positive,
        "segments": st.tuples(st.integers(3, 64), st.integers(2, 32)).map(list),
        "material": material,
    },
)
box = st.fixed_dictionaries(
    {"type": st.just("box"), "center": vec3},
    optional={"size": st.tuples(positive, positive, positive).map(list), "material": material},
)
light = st.fixed_dictionaries(
    {"type": st.just("point"), "position": vec3},
    optional={"intensity": positive, "range": st.none() | positive},
)
requests = st.fixed_dictionaries(
    {},
    optional={
        "size": st.integers(2, 2048),
        "position": vec3,
        "near": st.floats(0.01, 0.5, allow_nan=False),
        "seam": st.sampled_from(["fov", "none"]),
        "layout": st.sampled_from(["cross-horizontal", "strip-vertical", "equirect", "faces"]),
        "samples": st.sampled_from([1, 4, 8]),
        "exposure": positive,
        "scene": st.fixed_dictionaries(
            {},
            optional={
                "ambient": st.tuples(unit, unit, unit).map(list),
                "objects": st.lists(sphere | box, max_size=3),
                "lights": st.lists(light, max_size=2),
            },
        ),
    },
)


def _respell(value: Any, rng: random.Random) -> Any:
    """The same meaning, spelled differently: shuffled keys, integral floats as ints."""
    if isinstance(value, dict):
        items = list(value.items())
        rng.shuffle(items)
        return {k: _respell(v, rng) for k, v in items}
    if isinstance(value, list):
        return [_respell(v, rng) for v in value]
    if isinstance(value, float) and value.is_integer() and rng.random() < 0.5:
        return int(value)
    return value


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(requests, st.randoms(use_true_random=False))
def test_spelling_does_not_change_the_key(data: dict[str, Any], rng: random.Random) -> None:
    req = validate_request(data)
    # Filled-in defaults, respelled, mean the same request.
    full = json.loads(canonical_json(req))
    assert key_of(_respell(full, rng)) == cache_key(req)
    assert key_of(_respell(data, rng)) == cache_key(req)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(requests, min_size=2, max_size=6))
def test_distinct_requests_get_distinct_keys(batch: list[dict[str, Any]]) -> None:
    reqs = [validate_request(data) for data in batch]
    canons = [canonical_json(req) for req in reqs]
    for req, canon in zip(reqs, canons, strict=True):
        # The canonical text holds the whole meaning: it reads back as the same request.
        assert RenderRequest.model_validate_json(canon) == req
    for a in range(len(reqs)):
        for b in range(a + 1, len(reqs)):
            # Two meanings (validated models) differ exactly when their canonical texts do,
            # and the key follows the text.
            same = reqs[a] == reqs[b]
            assert (canons[a] == canons[b]) == same, (canons[a], canons[b])
            assert (cache_key(reqs[a]) == cache_key(reqs[b])) == same


@settings(max_examples=150, deadline=None)
@given(requests, st.sampled_from(["size", "exposure", "position", "seam", "objects"]))
def test_changing_any_field_changes_the_key(data: dict[str, Any], field: str) -> None:
    req = validate_request(data)
    changed = json.loads(canonical_json(req))
    if field == "size":
        changed["size"] = req.size + 1 if req.size < 2048 else 2047
    elif field == "exposure":
        changed["exposure"] = req.exposure * 2
    elif field == "position":
        changed["position"][1] += 0.5
    elif field == "seam":
        changed["seam"] = "none" if req.seam == "fov" else "fov"
    else:
        changed["scene"]["objects"].append({"type": "box", "center": [9, 9, 9]})
    assert key_of(changed) != cache_key(req)
