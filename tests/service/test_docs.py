"""The documentation stays true: the committed OpenAPI document matches the app (and the live
server), every schema field is described with an example, the manual's curl examples work as
written (docs/service.md), its tables list every setting and error, and the Dockerfile shares
make's packages."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import httpx

from app.http.errors import ERROR_TABLE
from app.main import create_app
from app.openapi_spec import build_openapi
from app.settings import ServiceSettings

from .conftest import CUBEPROBE, ROOT, LiveServer

SPEC_PATH = ROOT / "openapi" / "openapi.json"
SERVICE_DOCS = (ROOT / "docs" / "service.md").read_text()
# The settings and errors tables: the service's own, then those of batches and scale-out.
TABLE_PAGES = [ROOT / "docs" / name for name in ("service.md", "batches.md", "scaleout.md")]


def _generated() -> dict[str, Any]:
    return build_openapi(create_app(ServiceSettings.model_construct()))


def test_committed_openapi_matches_the_app() -> None:
    committed = json.loads(SPEC_PATH.read_text())
    assert committed == _generated(), "openapi/openapi.json is stale: run `make openapi`"
    check = subprocess.run([CUBEPROBE, "openapi", "--check", "-o", str(SPEC_PATH)], timeout=60)
    assert check.returncode == 0


def test_served_openapi_matches_the_committed_file(server: LiveServer) -> None:
    served = httpx.get(f"{server.url}/openapi.json", timeout=10).json()
    assert served == json.loads(SPEC_PATH.read_text())


def test_openapi_check_detects_drift(tmp_path: Path) -> None:
    stale = tmp_path / "openapi.json"
    spec = json.loads(SPEC_PATH.read_text())
    spec["info"]["version"] = "0.0.0-stale"
    stale.write_text(json.dumps(spec))
    check = subprocess.run(
        [CUBEPROBE, "openapi", "--check", "-o", str(stale)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert check.returncode == 1 and "make openapi" in check.stderr


def test_every_model_and_field_is_described_with_an_example() -> None:
    spec = _generated()
    missing = []
    for name, schema in spec["components"]["schemas"].items():
        if not schema.get("description"):
            missing.append(f"{name}: no description")
        for prop, sub in schema.get("properties", {}).items():
            if not sub.get("description"):
                missing.append(f"{name}.{prop}: no description")
            if not (sub.get("examples") or "example" in sub):
                missing.append(f"{name}.{prop}: no example")
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            assert op.get("summary") and op.get("description"), (path, method)
            for param in op.get("parameters", []):
                assert param.get("description"), (path, method, param["name"])
                assert (
                    param.get("examples") or param.get("example") or "examples" in param["schema"]
                ), (
                    path,
                    method,
                    param["name"],
                )
            for status, response in op["responses"].items():
                assert response.get("description"), (path, method, status)
                if status.startswith(("4", "5")) and path.startswith("/cubemap"):
                    assert list(response["content"]) == ["application/problem+json"], (path, status)
    assert not missing, "\n".join(missing)
    post = spec["paths"]["/cubemap"]["post"]
    body = post["requestBody"]["content"]["application/json"]
    assert body["schema"] == {"$ref": "#/components/schemas/RenderRequest"}
    assert post["responses"]["201"]["content"]["application/json"]["schema"] == {
        "$ref": "#/components/schemas/RenderInfo"
    }


def _curl_block() -> str:
    marker = SERVICE_DOCS.index("<!-- service-curl-examples")
    match = re.search(r"```sh\n(.*?)```", SERVICE_DOCS[marker:], re.S)
    assert match, "the curl block after the marker is missing"
    return match.group(1)


def test_manual_curl_examples_work_as_written(
    start_server: Callable[..., AbstractContextManager[LiveServer]], tmp_path: Path
) -> None:
    assert shutil.which("curl"), "curl is needed to check the manual's examples"
    with start_server() as server:  # its own, empty cache: the first POST must be a miss
        _run_curl_block(server, tmp_path)


def _run_curl_block(server: LiveServer, tmp_path: Path) -> None:
    block = _curl_block()
    assert "http://127.0.0.1:8000" in block
    script = "set -euo pipefail\n" + block.replace("http://127.0.0.1:8000", server.url)
    (tmp_path / "examples").mkdir()
    shutil.copy(ROOT / "examples" / "demo.json", tmp_path / "examples" / "demo.json")
    run = subprocess.run(
        ["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    out = run.stdout
    probe = (tmp_path / "probe.png").read_bytes()
    assert probe.startswith(b"\x89PNG")
    assert (tmp_path / "again.png").read_bytes() == probe
    assert (tmp_path / "stored.png").read_bytes() == probe
    assert (tmp_path / "first-kb.bin").read_bytes() == probe[:1024]
    assert (tmp_path / "probe.ktx2").read_bytes()[:4] == b"\xabKTX"
    # The two POSTs that print their headers: the first renders, the second is a hit.
    assert re.findall(r"(?im)^x-cache: (\w+)", out)[:2] == ["miss", "hit"], out[:2000]
    assert re.search(r"(?m)^304$", out), "the If-None-Match example should print 304"
    assert '"status":422' in out and "size:" in out
    assert '{"status":"ok"}' in out
    assert "cubeprobe_renders_total" in out


def test_manual_tables_list_every_setting_and_error() -> None:
    section = "\n".join(page.read_text() for page in TABLE_PAGES)
    for name in ServiceSettings.model_fields:
        assert f"`CUBEPROBE_{name.upper()}`" in section, name
    for rule in ERROR_TABLE:
        if rule.status:  # the HTTPException rule takes its status from the exception
            assert re.search(rf"\| {rule.status}[ ,|].*`{rule.slug}`", section), rule.slug


def test_dockerfile_uses_the_shared_package_list() -> None:
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert "COPY system-packages.txt" in dockerfile
    assert "system-packages.txt | xargs apt-get install" in dockerfile
    assert "grep -v '^\\#' system-packages.txt" in (ROOT / "Makefile").read_text()
    assert re.search(r"^FROM python:3\.\d+-slim", dockerfile, re.M)
    assert re.search(r"^USER (?!root)\w+", dockerfile, re.M)
    assert re.search(r"^EXPOSE 8000$", dockerfile, re.M)
    assert re.search(r"^HEALTHCHECK .*\n?.*/healthz", dockerfile, re.M)
    packages = [
        line.strip()
        for line in (ROOT / "system-packages.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    assert "libegl1" in packages and any("mesa" in p for p in packages)
