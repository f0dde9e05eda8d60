"""Engine test pages served from disk through Playwright's request routing, no server: the
harnesses in three_page/, node_modules/ (three, @babylonjs/core), app/static/ as the service
serves it, and test files under /files/."""

from __future__ import annotations

import mimetypes
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .conftest import WAIT_MS

ROOT = Path(__file__).resolve().parents[2]
HARNESS = Path(__file__).resolve().parent / "three_page"
ORIGIN = "http://cubeprobe.test"
MODULE = ROOT / "app" / "static" / "cubeprobe-three.js"
ROOTS = {
    "/node_modules/": ROOT / "node_modules",
    "/static/": ROOT / "app" / "static",
    "/harness/": HARNESS,
    "/copy/cubeprobe-three.js": MODULE,  # the module alone, as a user's copy
    "/copy/cubeprobe-babylon.js": ROOT / "app" / "static" / "cubeprobe-babylon.js",
}


def _fulfil(route: Any, files: dict[str, bytes]) -> None:
    path = route.request.url[len(ORIGIN) :].split("?")[0]
    if path.startswith("/files/") and path[7:] in files:
        route.fulfill(status=200, body=files[path[7:]], content_type="application/octet-stream")
        return
    for prefix, root in ROOTS.items():
        if path.startswith(prefix):
            target = (root / path[len(prefix) :]).resolve() if root.is_dir() else root
            inside = target == root or root.resolve() in target.parents
            if target.is_file() and inside:
                kind = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
                if target.suffix in (".js", ".mjs"):
                    kind = "text/javascript"
                route.fulfill(status=200, body=target.read_bytes(), content_type=kind)
                return
    route.fulfill(status=404, body="not found")


@contextmanager
def engine_page(browser: Any, files: dict[str, bytes], name: str) -> Iterator[Any]:
    """A page on three_page/`name`, ready (body[data-ready]); fails on any page error."""
    context = browser.new_context(viewport={"width": 800, "height": 600})
    context.set_default_timeout(WAIT_MS)
    context.route(f"{ORIGIN}/**", lambda route: _fulfil(route, files))
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{ORIGIN}/harness/{name}")
    page.wait_for_selector("body[data-ready=true]", state="attached", timeout=WAIT_MS)
    try:
        yield page
    finally:
        context.close()
    assert errors == []
