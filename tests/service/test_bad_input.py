"""What it must show, 5: bad input. The renderer issue's list over HTTP (httpx ASGI
transport), a 40 MiB body, invalid JSON and wrong content types (real uvicorn), and a
schemathesis run against openapi/openapi.json and a live server."""

from __future__ import annotations

import json
import re
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from .conftest import (
    BIN,
    ROOT,
    AsgiClient,
    LiveServer,
    asgi_app,
    metric_value,
    run_server,
    unique_request,
)

MiB = 1 << 20
SPHERE = {"type": "sphere", "center": [0, 0, -3], "radius": 1.0}
TRIANGLE_MESH = {"type": "mesh", "positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}


@pytest.fixture(scope="module")
def asgi(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AsgiClient]:
    settings = {"max_objects": 5, "max_output_bytes": 64 * MiB}
    with asgi_app(tmp_path_factory.mktemp("asgi"), **settings) as (_, client):
        yield client


def _post_text(
    client: AsgiClient | httpx.Client, text: str | bytes, **headers: str
) -> httpx.Response:
    return client.post(
        "/cubemap", content=text, headers={"Content-Type": "application/json", **headers}
    )


def metric(client: AsgiClient, name: str, **labels: str) -> float:
    return metric_value(client.get("/metrics").text, name, **labels)


def assert_problem(r: httpx.Response, status: int, *fragments: str) -> dict[str, Any]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/problem+json"
    problem = r.json()
    assert problem["status"] == status
    assert {"type", "title", "detail", "instance"} <= problem.keys()
    for fragment in fragments:
        assert fragment in problem["detail"], problem["detail"]
    # Nothing internal leaks: no traceback, no source paths.
    for leak in ("Traceback", ".py", str(ROOT), "/work/", "site-packages"):
        assert leak not in r.text
    assert r.headers["cache-control"] == "no-store"
    return problem


BAD_REQUESTS: list[tuple[str, str, str]] = [
    ("size 0", '{"size": 0}', "size"),
    ("size 1 with fov", '{"size": 1, "seam": "fov"}', "size: must be at least 2"),
    ("size 10^9", '{"size": 1000000000}', "size: must be at most"),
    ("size 'abc'", '{"size": "abc"}', "size"),
    ("NaN position", '{"position": [NaN, 0, 0]}', "position[0]"),
    ("Infinity exposure", '{"exposure": Infinity}', "exposure"),
    ("-Infinity deep", json.dumps({"scene": {"objects": [{**SPHERE, "center": [0, 0, -1]}]}})
     .replace("-1]", "-Infinity]"), "scene.objects[0].center[2]"),
    ("NaN radius", json.dumps({"scene": {"objects": [SPHERE]}}).replace("1.0", "NaN"),
     "scene.objects[0].radius"),
    ("negative radius", json.dumps({"scene": {"objects": [{**SPHERE, "radius": -1}]}}),
     "scene.objects[0].radius"),
    ("mesh index out of range",
     json.dumps({"scene": {"objects": [{**TRIANGLE_MESH, "indices": [[0, 1, 7]]}]}}),
     "scene.objects[0].indices[0][2]: vertex index 7 out of range"),
    ("unknown top-level field", '{"colour": [1, 0, 0]}', "colour"),
    ("unknown nested field", json.dumps({"scene": {"objects": [{**SPHERE, "radios": 2}]}}),
     "scene.objects[0].radios"),
    ("too many objects", json.dumps({"scene": {"objects": [SPHERE] * 6}}), "scene.objects"),
    ("not an object", "[1, 2, 3]", "body"),
    ("far before near", '{"near": 5, "far": 1}', "far"),
    ("bounces 4", '{"scene": {"bounces": 4}}', "scene.bounces"),
    ("bounces -1", '{"scene": {"bounces": -1}}', "scene.bounces"),
    ("bounces 1.5", '{"scene": {"bounces": 1.5}}', "scene.bounces"),
    ("negative sky_light", '{"scene": {"sky_light": -0.5}}', "scene.sky_light"),
    ("sky turbidity 0.5", '{"scene": {"background": {"type": "sky", "turbidity": 0.5}}}',
     "scene.background.turbidity"),
    ("sky sun at 95 degrees",
     '{"scene": {"background": {"type": "sky", "sun_elevation": 95}}}',
     "scene.background.sun_elevation"),
    ("sky sun two ways",
     '{"scene": {"background": {"type": "sky", "sun_elevation": 20, "sun_light": "sun"}}}',
     "scene.background.sun_light"),
    ("sky sun light unknown",
     '{"scene": {"background": {"type": "sky", "sun_light": "sun"}}}',
     "scene.background.sun_light"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("label", "body", "fragment"), BAD_REQUESTS, ids=[b[0] for b in BAD_REQUESTS]
)
def test_invalid_requests_answer_422_naming_the_field(
    asgi: AsgiClient, label: str, body: str, fragment: str
) -> None:
    problem = assert_problem(_post_text(asgi, body), 422, fragment)
    assert problem["type"].endswith("invalid-request")
    assert problem["errors"] and all({"field", "message"} <= e.keys() for e in problem["errors"])


def test_nan_anywhere_is_rejected(asgi: AsgiClient) -> None:
    # Every number of a full request, one at a time, replaced by NaN, Infinity or -Infinity.
    base = {
        "size": 8,
        "position": [0.5, 1, -2],
        "scene": {"objects": [SPHERE], "lights": [{"type": "point", "position": [1, 2, 3]}]},
    }
    text = json.dumps(base)
    numbers = list(re.finditer(r"-?\d+(\.\d+)?", text))
    assert len(numbers) == 11
    tokens = ["NaN", "Infinity", "-Infinity"]
    for i, match in enumerate(numbers):
        bad = text[: match.start()] + tokens[i % 3] + text[match.end() :]
        r = _post_text(asgi, bad)
        assert r.status_code == 422, (bad, r.text)
        assert "finite" in r.text or "greater" in r.text or "integer" in r.text, r.text


def test_output_size_guard_rejects_before_rendering(asgi: AsgiClient) -> None:
    # 2048^2 texels x 12 (cross) x 4 bytes = 192 MiB > the 64 MiB this app allows.
    before = asgi.get("/metrics").text
    problem = assert_problem(asgi.post("/cubemap", json={"size": 2048}), 422, "size", "MiB")
    assert problem["type"].endswith("output-too-large")
    # 6 faces x 2048^2 x 8 bytes of rgba16f = 192 MiB too.
    ktx = {"size": 2048, "format": "ktx2", "pixel": "rgba16f"}
    assert_problem(asgi.post("/cubemap", json=ktx), 422, "size")
    assert metric(asgi, "cubeprobe_renders_total") == metric_value(
        before, "cubeprobe_renders_total"
    )
    # Below the bound (512: 12 MiB as a cross) it renders.
    assert asgi.post("/cubemap", json=unique_request(size=512)).status_code == 200


def test_malformed_json_is_400(asgi: AsgiClient) -> None:
    for text in ['{"size": 8', "{size: 8}", "", '{"size": 8}}', b"\xff\xfe"]:
        problem = assert_problem(_post_text(asgi, text), 400)
        assert problem["type"].endswith("malformed-json")
        assert problem["detail"].startswith("body: invalid JSON")


def test_wrong_or_missing_content_type_is_415(asgi: AsgiClient) -> None:
    body = json.dumps(unique_request())
    for content_type in ["text/plain", "application/x-www-form-urlencoded", "image/png"]:
        r = asgi.post("/cubemap", content=body, headers={"Content-Type": content_type})
        assert_problem(r, 415, "application/json")
    assert_problem(asgi.post("/cubemap", content=body), 415)
    ok = asgi.post(
        "/cubemap", content=body, headers={"Content-Type": "application/json; charset=utf-8"}
    )
    assert ok.status_code == 200


def test_bad_key_and_extension_in_path(asgi: AsgiClient) -> None:
    assert_problem(asgi.get("/cubemap/" + "z" * 64 + ".png"), 422, "key")
    assert_problem(asgi.get("/cubemap/" + "a" * 64 + ".exe"), 422, "ext")
    # Decoded, the path has slashes, so no route matches: the key pattern is never bypassed.
    assert_problem(asgi.get("/cubemap/..%2F..%2Fetc%2Fpasswd.png"), 404)


def test_unknown_route_and_method_are_problems(asgi: AsgiClient) -> None:
    assert_problem(asgi.get("/nothing-here"), 404)
    r = asgi.request("DELETE", "/cubemap")
    assert_problem(r, 405)
    assert r.headers["allow"] == "POST"


# -- against a real uvicorn ---------------------------------------------------------------


@pytest.fixture(scope="module")
def small_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    tmp: Path = tmp_path_factory.mktemp("limits")
    with run_server(tmp, workers=1, max_body_bytes=MiB) as live:
        yield live


def test_body_limits_over_http(server: LiveServer) -> None:
    padding = " " * (40 * MiB)
    body = '{"size": 8' + padding + "}"
    with server.client() as http:
        r = _post_text(http, body)
        assert_problem(r, 413, "limit")
        # Without Content-Length (chunked), the limit is enforced while reading.
        chunks = (padding[i : i + MiB].encode() for i in range(0, len(padding), MiB))
        r = http.post("/cubemap", content=chunks, headers={"Content-Type": "application/json"})
        assert_problem(r, 413)
        assert_problem(_post_text(http, '{"size": '), 400)
        assert_problem(
            http.post("/cubemap", content=b"{}", headers={"Content-Type": "text/plain"}), 415
        )
        # The server is fine afterwards.
        assert http.post("/cubemap", json=unique_request(size=8)).status_code == 200


def test_body_limit_setting_applies(small_server: LiveServer) -> None:
    with small_server.client() as http:
        big = json.dumps({"scene": {"objects": [{"type": "box", "center": [0, 0, 0]}] * 30000}})
        assert len(big) > MiB
        assert_problem(_post_text(http, big), 413)
        fits = json.dumps({"size": 8, "scene": {"objects": [SPHERE] * 100}})
        assert _post_text(http, fits).status_code == 200


_WARNING = re.compile(r"^\S+:\d+: \w*Warning: ")  # warnings.showwarning's first line


def _log_records(text: str) -> list[dict[str, Any]]:
    """Every line of a server log as JSON. A Python warning (its line and the indented source
    line after it) is let through; any other plain text, a traceback above all, fails."""
    records, stray = [], []
    lines = text.splitlines()
    for n, line in enumerate(lines):
        if _WARNING.match(line) or (n and _WARNING.match(lines[n - 1]) and line[:1] == " "):
            continue
        try:
            records.append(dict(json.loads(line)))
        except ValueError:
            stray.append(line)
    assert not stray, "plain text in the server log:\n" + "\n".join(stray[:20])
    return records


@pytest.mark.timeout(560)  # the schemathesis run's own bound below, plus the server's start
def test_schemathesis_finds_no_5xx_and_conformant_responses(tmp_path: Path) -> None:
    # Every check, every operation (batches too), against the live server's own document
    # (it states this server's limits and, with keys, a required bearer scheme, so
    # `ignored_auth` is meaningful). `positive_data_acceptance` also accepts 422: a
    # schema-valid request may still break a rule JSON Schema cannot state (far > near, a
    # 1-texel face with seam 'fov', format-only fields, a grid's product of counts, the
    # triangle total); every other answer to valid data (400, 415, 5xx) fails it.
    key = "schemathesis-test-key"
    limits = {"max_size": 64, "max_objects": 20, "max_triangles": 20_000, "batch_max_items": 4}
    config = tmp_path / "schemathesis.toml"
    statuses = '["2xx", "3xx", "401", "404", "422"]'
    config.write_text(f"[checks.positive_data_acceptance]\nexpected-statuses = {statuses}\n")
    with run_server(tmp_path, workers=2, api_keys=[key], **limits) as live:
        cmd = [
            str(BIN / "schemathesis"), "--config-file", str(config),
            "run", f"{live.url}/openapi.json",
            "--url", live.url,
            "--checks", "all",
            # Schemathesis cannot generate GLB bodies; tests/service/test_scenes.py fuzzes them.
            "--exclude-operation-id", "uploadScene",
            "--max-examples", "20",
            "--seed", "20261212",
            "--request-timeout", "60",
            "-H", f"Authorization: Bearer {key}",
        ]  # fmt: skip
        log_start = len(live.log())
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=420, cwd=tmp_path)
        out = run.stdout + run.stderr
        assert run.returncode == 0, out[-6000:]
        summary = re.search(r"Test cases:\s*\n\s*(\d+) generated, (\d+) passed(.*)", out)
        assert summary, out[-3000:]
        generated, passed, rest = int(summary[1]), int(summary[2]), summary[3]
        assert generated > 1000 and passed == generated and "fail" not in rest, out[-3000:]
        # all but the GLB upload: cubemap, batches, scenes, images, brdf-lut, health, docs
        assert "Tested: 20" in out, out[-3000:]
        lines = _log_records(live.log()[log_start:])
    served = [line for line in lines if line.get("event") == "request"]
    assert len(served) >= 500
    errors = [line for line in served if line["status"] >= 500]
    assert not errors, errors[:5]
