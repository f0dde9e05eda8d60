"""Fixtures for the preview page tests: a real `cubeprobe serve` on a loopback port, and Debian's
Chromium driven by Playwright (no browser download: `make test-deps` installs `chromium` from
test-system-packages.txt).

WebGL2 without a GPU: Chromium's ANGLE on SwiftShader (`--use-angle=swiftshader`), which newer
Chromium versions only allow with `--enable-unsafe-swiftshader`.
"""

from __future__ import annotations

import base64
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.service.conftest import LiveServer as Server
from tests.service.conftest import run_server

ROOT = Path(__file__).resolve().parents[2]
SCREENSHOTS = ROOT / "test-output" / "screenshots"
# Longest wait for anything in the page (a render at these sizes: < 1 s when idle): only a
# bound on a hung test, so generous; a loaded machine makes the waits longer, never red.
WAIT_MS = 120_000

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


def chromium_path() -> str:
    for candidate in (os.environ.get("CUBEPROBE_CHROMIUM"), "/usr/bin/chromium"):
        if candidate and Path(candidate).exists():
            return candidate
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found:
        return found
    pytest.fail(
        "no Chromium for the browser tests: `make test-deps` installs Debian's `chromium` "
        "(or set CUBEPROBE_CHROMIUM to a Chromium binary)"
    )


@pytest.fixture(scope="package")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The shared server: two workers, its own data directory."""
    with run_server(tmp_path_factory.mktemp("preview"), workers=2, log_level="warning") as live:
        yield live


# Package scope, not session: while Playwright's sync API is running, the main thread has an
# event loop, and the rest of the suite's asyncio.run() calls would fail.
@pytest.fixture(scope="package")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("the browser tests need Playwright: pip install -e '.[test]'")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS, timeout=180_000)
        try:
            yield b
        finally:
            b.close()


@dataclass
class PageLog:
    """What the page said: console messages, uncaught errors, failed and foreign requests."""

    console: list[tuple[str, str]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)
    dialogs: list[str] = field(default_factory=list)

    def console_errors(self, allow: tuple[str, ...] = ()) -> list[str]:
        return [
            text
            for kind, text in self.console
            if kind == "error" and not any(a in text for a in allow)
        ]


# Runs before any page script: collects CSP violations the page could not otherwise report.
CSP_PROBE = """
window.__csp = [];
document.addEventListener('securitypolicyviolation', (e) => {
  window.__csp.push(`${e.violatedDirective} ${e.blockedURI} ${e.sourceFile}:${e.lineNumber}`);
});
"""


@dataclass
class PreviewPage:
    page: Any
    log: PageLog
    url: str

    def open(self) -> None:
        self.page.goto(self.url + "/")
        self.page.wait_for_selector("body[data-ready=true]", timeout=WAIT_MS)

    def viewer(self) -> dict[str, Any]:
        return dict(self.page.evaluate("cubeprobeViewer.state()"))

    def pick(self, example: str) -> None:
        self.page.select_option("#example-select", example)

    def click_render(self) -> dict[str, Any]:
        """Click Render and wait until that attempt has finished; returns the page state."""
        before = self.page.evaluate("cubeprobePage.state().renders")
        self.page.click("#render-btn")
        self.page.wait_for_function(
            "(n) => cubeprobePage.state().renders > n", arg=before, timeout=WAIT_MS
        )
        return dict(self.page.evaluate("cubeprobePage.state()"))

    def render(self) -> dict[str, Any]:
        """Click Render and wait for the result and the viewer; returns the JSON answer."""
        state = self.click_render()
        assert state["error"] is None, state["error"]
        self.wait_viewer(state["info"]["key"], split=None)
        return dict(state["info"])

    def wait_viewer(self, key: str | None = None, split: bool | None = False) -> None:
        """Wait until the viewer shows the probe of `key` (any when None): one probe, two in
        the split view, or either when `split` is None."""
        self.page.wait_for_function(
            "([key, split]) => { const s = cubeprobeViewer.state(); if (s.busy) return false;"
            " const n = split === null ? s.probes.length > 0 : s.probes.length === (split ? 2 : 1);"
            " return n && (key === null || s.key === key); }",
            arg=[key, split],
            timeout=WAIT_MS,
        )
        assert self.viewer()["error"] is None

    def read(self, x: int, y: int, w: int, h: int) -> np.ndarray:
        """Viewer canvas pixels as an (h, w, 4) uint8 array, rows top first."""
        text = self.page.evaluate(f"cubeprobeViewer.readBase64({x}, {y}, {w}, {h})")
        return np.frombuffer(base64.b64decode(text), dtype=np.uint8).reshape(h, w, 4)

    def screenshot(self, name: str) -> Path:
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        path = SCREENSHOTS / f"{name}.png"
        self.page.screenshot(path=str(path))
        return path


@contextmanager
def open_preview(browser: Any, url: str) -> Iterator[PreviewPage]:
    """A fresh browser context (empty storage) on the preview page at `url`, with its log."""
    context = browser.new_context(viewport={"width": 1500, "height": 950})
    context.set_default_timeout(WAIT_MS)
    page = context.new_page()
    log = PageLog()
    page.on("console", lambda m: log.console.append((m.type, m.text)))
    page.on("pageerror", lambda e: log.errors.append(str(e)))
    page.on("requestfailed", lambda r: log.failed.append(f"{r.url} {r.failure}"))
    page.on("request", lambda r: log.requests.append(r.url))

    def on_dialog(d: Any) -> None:
        log.dialogs.append(d.message)
        d.dismiss()

    page.on("dialog", on_dialog)
    page.add_init_script(CSP_PROBE)
    pp = PreviewPage(page, log, url)
    try:
        pp.open()
        yield pp
    finally:
        context.close()


@pytest.fixture
def preview(browser: Any, server: Server) -> Iterator[PreviewPage]:
    with open_preview(browser, server.url) as pp:
        yield pp
