"""The preview's routes without a browser: what `/` and `/static/` serve, and what they refuse;
and that the vendored libraries are the npm packages' files."""

from __future__ import annotations

import httpx
import pytest

from .conftest import Server
from .vendor import FILES, NODE_MODULES, VENDOR, vendored_text


def test_index_and_static_files(server: Server) -> None:
    with httpx.Client(base_url=server.url, timeout=10) as c:
        page = c.get("/")
        assert page.status_code == 200
        assert page.headers["content-type"].startswith("text/html")
        assert "default-src 'none'" in page.headers["content-security-policy"]
        assert "<script" in page.text and "<script>" not in page.text  # no inline script
        assert " style=" not in page.text  # no inline styles either
        js = c.get("/static/js/main.js")
        assert js.status_code == 200
        assert js.headers["content-type"].startswith("text/javascript")
        assert js.headers["x-content-type-options"] == "nosniff"
        assert "content-security-policy" not in js.headers
        again = c.get("/static/js/main.js", headers={"If-None-Match": js.headers["etag"]})
        assert again.status_code == 304
        assert c.get("/static/css/app.css").headers["content-type"].startswith("text/css")
        assert c.get("/static/vendor/ktx-parse/ktx-parse.js").status_code == 200
        examples = c.get("/preview/examples.json").json()
        assert [e["id"] for e in examples][:4] == ["demo", "direction", "markers", "room"]
        # Not in the API's OpenAPI document.
        paths = c.get("/openapi.json").json()["paths"]
        assert not any(p == "/" or p.startswith(("/static", "/preview")) for p in paths)


@pytest.mark.parametrize(
    "path",
    [
        "/static/../main.py",
        "/static/%2e%2e/main.py",
        "/static/..%2fmain.py",
        "/static/%2e%2e/%2e%2e/pyproject.toml",
        "/static/js/",
        "/static/missing.js",
        "/static/vendor/VERSIONS.sh",
        "/static/js/%00.js",  # an embedded NUL byte
    ],
)
def test_static_refuses_what_is_not_a_page_file(server: Server, path: str) -> None:
    r = httpx.get(server.url + path, timeout=10)
    assert r.status_code == 404, (path, r.status_code)
    assert r.headers["content-type"] == "application/problem+json"


@pytest.mark.parametrize("target", sorted(FILES))
def test_vendored_copies_match_node_modules(target: str) -> None:
    source = NODE_MODULES / FILES[target]
    # make test-deps runs npm install; a missing package is a failure, not a skip
    assert source.exists(), f"{source} missing: run make test-deps"
    assert (VENDOR / target).read_text() == vendored_text(source), (
        f"app/static/vendor/{target} differs from node_modules: python -m tests.browser.vendor"
    )
