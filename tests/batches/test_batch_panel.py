"""The preview page's batch panel in Chromium: bake the editor's scene on a grid, watch the
progress, download the archive; 422 field errors are listed. Uses the browser set-up of
tests/browser (Debian's Chromium through Playwright)."""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.browser.conftest import CHROMIUM_ARGS, chromium_path
from tests.service.conftest import LiveServer

WAIT_MS = 60_000


@pytest.fixture
def page(batch_server: LiveServer) -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(accept_downloads=True)
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.goto(batch_server.url + "/")
            page.wait_for_selector("body[data-ready=true]", timeout=WAIT_MS)
            page.wait_for_selector("#batch-panel .batch-submit", timeout=WAIT_MS)
            yield page
            # The browser logs every 4xx; the 422 the error test provokes is expected.
            assert [e for e in errors if "status of 422" not in e] == []
        finally:
            browser.close()


def _set_request(page: Any, request: dict[str, Any]) -> None:
    page.fill("#json-text", json.dumps(request))
    page.dispatch_event("#json-text", "input")


def _grid(page: Any, count: tuple[int, int, int]) -> None:
    for i, n in enumerate(count):
        page.fill(f'[data-grid="count.{i}"]', str(n))


def test_bake_a_grid_and_download_the_archive(page: Any, tmp_path: Path) -> None:
    request = {
        "size": 16,
        "exposure": 1.2345,
        "position": [9.0, 9.0, 9.0],  # replaced by the grid
        "scene": {"objects": [{"type": "sphere", "center": [0, 1, -3]}]},
    }
    _set_request(page, request)
    _grid(page, (2, 1, 2))
    page.click("#batch-panel .batch-submit")
    page.wait_for_function("() => cubeprobeBatch.state().status === 'done'", timeout=WAIT_MS)
    state = page.evaluate("() => cubeprobeBatch.state()")
    assert (state["total"], state["done"], state["failed"]) == (4, 4, 0)
    assert page.eval_on_selector("#batch-panel progress", "p => [p.value, p.max]") == [4, 4]
    assert "4/4 done" in page.inner_text("#batch-panel .batch-status")
    with page.expect_download(timeout=WAIT_MS) as info:
        page.click("#batch-panel .batch-download")
    path = tmp_path / "batch.zip"
    info.value.save_as(path)
    with zipfile.ZipFile(path) as zf:
        doc = json.loads(zf.read("manifest.json"))
        assert doc["count"] == 4 and len(zf.namelist()) == 5
        assert {p["size"] for p in doc["probes"]} == {16}
        assert doc["probes"][1]["position"] == [2.0, 1.25, -2.0]


def test_field_errors_are_listed(page: Any) -> None:
    _set_request(page, {"size": 16, "scene": {}})
    _grid(page, (1, 0, 1))
    page.click("#batch-panel .batch-submit")
    page.wait_for_function("() => cubeprobeBatch.state().status === 'error'", timeout=WAIT_MS)
    assert "grid.count[1]" in page.inner_text("#batch-panel .batch-errors")
