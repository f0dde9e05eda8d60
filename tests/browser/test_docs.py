"""`/docs`: Swagger UI over /openapi.json, served without a CDN and started without an
inline script, so it works offline and under the strict Content-Security-Policy."""

from __future__ import annotations

import re
from typing import Any

import httpx
import pytest

from .conftest import CSP_PROBE, WAIT_MS, Server


def test_docs_page_and_its_assets(server: Server) -> None:
    with httpx.Client(base_url=server.url, timeout=10) as c:
        page = c.get("/docs")
        assert page.status_code == 200
        assert page.headers["content-type"].startswith("text/html")
        assert "script-src 'self'" in page.headers["content-security-policy"]
        assert "<script>" not in page.text  # no inline script
        links = re.findall(r'(?:src|href)="([^"]*)"', page.text)
        assert links and all(link.startswith("/") for link in links), links  # this origin
        js = c.get("/docs/assets/swagger-ui-bundle.js")
        assert js.status_code == 200 and js.headers["content-type"].startswith("text/javascript")
        assert "SwaggerUIBundle" in js.text
        assert c.get("/docs/assets/swagger-ui.css").headers["content-type"].startswith("text/css")
        again = c.get("/docs/assets/swagger-ui.css", headers={"If-None-Match": js.headers["etag"]})
        assert again.status_code == 200  # another file's ETag does not match
        assert "/docs" not in c.get("/openapi.json").json()["paths"]


@pytest.mark.parametrize(
    "path", ["/docs/assets/redoc.standalone.js", "/docs/assets/../core.py", "/docs/assets/x"]
)
def test_docs_assets_are_only_the_swagger_files(server: Server, path: str) -> None:
    r = httpx.get(server.url + path, timeout=10)
    assert r.status_code == 404, (path, r.status_code)


def test_swagger_ui_lists_the_api_and_runs_a_request(server: Server, browser: Any) -> None:
    context = browser.new_context()
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    foreign: list[str] = []
    ours = (server.url, "blob:" + server.url)  # Swagger UI shows image answers from a blob:
    page.on("request", lambda r: None if r.url.startswith(ours) else foreign.append(r.url))
    page.add_init_script(CSP_PROBE)
    try:
        page.goto(server.url + "/docs")
        page.wait_for_selector(".opblock", timeout=WAIT_MS)
        paths = page.locator(".opblock-summary-path").all_inner_texts()
        assert "/cubemap" in paths and "/batches" in paths
        # Try it out: POST /cubemap with the example body from the OpenAPI document.
        page.click("#operations-cubemap-createCubemap .opblock-summary")
        page.click("#operations-cubemap-createCubemap .try-out__btn")
        page.click("#operations-cubemap-createCubemap .execute")
        op = "#operations-cubemap-createCubemap"
        status = page.locator(f"{op} .live-responses-table tbody .response-col_status")
        status.first.wait_for(timeout=WAIT_MS)
        assert status.first.inner_text().strip().startswith("200")
        assert page.evaluate("window.__csp") == []
        assert errors == [] and foreign == []
    finally:
        context.close()
