"""Fixtures: real `cubeprobe serve` processes on loopback ports, and in-process apps behind
httpx's ASGI transport. Every server is stopped by its fixture; every wait is bounded."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import anyio
import anyio.from_thread
import httpx
import pytest
from prometheus_client.parser import text_string_to_metric_families

from app.main import create_app
from app.settings import ServiceSettings
from tests.hooks import hook_env, hooks_in_environ, split_hooks

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
CUBEPROBE = str(BIN / "cubeprobe")
START_TIMEOUT_S = 90.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def unique_request(size: int = 32, **fields: Any) -> dict[str, Any]:
    """A small request no other test asks for (its exposure is unique), so cache state and
    render counters of a shared server stay predictable."""
    exposure = 1.0 + (uuid.uuid4().int % 10_000_000) / 1e9
    return {
        "size": size,
        "exposure": exposure,
        "scene": {
            "background": {"type": "gradient"},
            "lights": [{"type": "directional", "direction": [-0.4, -1.0, -0.3]}],
            "objects": [
                {"type": "sphere", "center": [0.0, 0.0, -3.0], "radius": 1.0},
                {"type": "box", "center": [2.0, 0.0, 0.0]},
            ],
        },
        **fields,
    }


def metric_value(text: str, name: str, **labels: str) -> float:
    """Sum of the samples called `name` whose labels include `labels`."""
    total = 0.0
    for family in text_string_to_metric_families(text):
        for sample in family.samples:
            if sample.name == name and all(sample.labels.get(k) == v for k, v in labels.items()):
                total += sample.value
    return total


@dataclass
class LiveServer:
    url: str
    proc: subprocess.Popen[bytes]
    data_dir: Path
    log_path: Path

    def client(self, **kwargs: Any) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=kwargs.pop("timeout", 60.0), **kwargs)

    def metric(self, name: str, **labels: str) -> float:
        text = httpx.get(f"{self.url}/metrics", timeout=10).text
        return metric_value(text, name, **labels)

    def renders(self) -> float:
        return self.metric("cubeprobe_renders_total", outcome="ok")

    def readyz(self) -> dict[str, Any]:
        return dict(httpx.get(f"{self.url}/readyz", timeout=10).json())

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)  # its own session: the server and its workers
            proc.wait(timeout=10)


@contextmanager
def run_server(tmp: Path, **settings: Any) -> Iterator[LiveServer]:
    """`cubeprobe serve` with CUBEPROBE_<NAME>=value for each setting; waits for /readyz.
    `test_<name>` arguments are test hooks (tests/hooks), not settings."""
    port = free_port()
    settings, hooks = split_hooks(settings)
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    values: dict[str, Any] = {"workers": 1, "data_dir": tmp / "data", "log_level": "info"}
    values.update(settings)
    for name, value in values.items():
        text = json.dumps(value) if isinstance(value, list) else str(value)
        env[f"CUBEPROBE_{name.upper()}"] = text
    env["CUBEPROBE_PORT"] = str(port)
    # The server runs this checkout (a worktree's), not wherever the venv's editable install
    # points; the mutants runner's PYTHONPATH (a mutated copy) is this ROOT already.
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    env = hook_env(env, hooks)
    log_path = tmp / f"server-{port}.log"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen(
            [CUBEPROBE, "serve"],
            env=env,
            cwd=tmp,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    server = LiveServer(f"http://127.0.0.1:{port}", proc, Path(values["data_dir"]), log_path)
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            if proc.poll() is not None:
                pytest.fail(f"server exited with {proc.returncode}:\n{server.log()[-3000:]}")
            try:
                if httpx.get(f"{server.url}/readyz", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"server not ready in {START_TIMEOUT_S} s:\n{server.log()[-3000:]}")
            time.sleep(0.1)
        yield server
    finally:
        _stop(proc)


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """The shared server: two workers, default limits."""
    with run_server(tmp_path_factory.mktemp("shared"), workers=2) as live:
        yield live


@pytest.fixture
def start_server(tmp_path: Path) -> Callable[..., AbstractContextManager[LiveServer]]:
    """A dedicated server for a test that needs its own settings: `with start_server(...)`."""
    return lambda **settings: run_server(tmp_path, **settings)


class AsgiClient:
    """Synchronous facade over httpx.AsyncClient + ASGITransport, run through an anyio portal
    (the app's lifespan, and so its worker pool, runs in the portal's event loop)."""

    def __init__(self, portal: anyio.from_thread.BlockingPortal, client: httpx.AsyncClient):
        self._portal = portal
        self._client = client

    def request(self, method: str, url: str, **kwargs: Any) -> httpx.Response:
        return self._portal.call(lambda: self._client.request(method, url, **kwargs))

    def get(self, url: str, **kwargs: Any) -> httpx.Response:
        return self.request("GET", url, **kwargs)

    def post(self, url: str, **kwargs: Any) -> httpx.Response:
        return self.request("POST", url, **kwargs)


@contextmanager
def asgi_app(tmp: Path, **settings: Any) -> Iterator[tuple[Any, AsgiClient]]:
    settings, hooks = split_hooks(settings)
    values: dict[str, Any] = {"workers": 1, "data_dir": tmp / "data"}
    values.update(settings)
    app = create_app(ServiceSettings(**values))
    with hooks_in_environ(hooks), anyio.from_thread.start_blocking_portal() as portal:
        with portal.wrap_async_context_manager(app.router.lifespan_context(app)):
            transport = httpx.ASGITransport(app=app)
            client = httpx.AsyncClient(transport=transport, base_url="http://testserver")
            try:
                yield app, AsgiClient(portal, client)
            finally:
                portal.call(client.aclose)
