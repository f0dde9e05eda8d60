"""Settings validated at start-up with a clear message; the CLI's subcommands; the client."""

from __future__ import annotations

import json
import os
import re
import subprocess
import time
from pathlib import Path

import httpx
import pytest

from app.client import CubeprobeClient, CubeprobeError, retry_after_seconds
from app.settings import ServiceSettings
from renderer.demo import demo_request
from renderer.limits import RenderLimits

from .conftest import CUBEPROBE, ROOT, LiveServer, unique_request


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    return {**env, **extra}


@pytest.mark.parametrize(
    ("name", "value", "says"),
    [
        ("CUBEPROBE_PORT", "eighty", "CUBEPROBE_PORT"),
        ("CUBEPROBE_WORKERS", "0", "CUBEPROBE_WORKERS"),
        ("CUBEPROBE_RENDER_DEADLINE_S", "-1", "CUBEPROBE_RENDER_DEADLINE_S"),
        ("CUBEPROBE_MAX_SIZE", "1", "CUBEPROBE_MAX_SIZE"),
        ("CUBEPROBE_CORS_ORIGINS", "example.org", "not an origin"),
        ("CUBEPROBE_LOG_LEVEL", "loud", "CUBEPROBE_LOG_LEVEL"),
    ],
)
def test_bad_settings_stop_serve_with_a_clear_message(name: str, value: str, says: str) -> None:
    run = subprocess.run(
        [CUBEPROBE, "serve"],
        env=_clean_env(**{name: value}),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2
    assert "invalid setting" in run.stderr and says in run.stderr, run.stderr
    assert "Traceback" not in run.stderr


@pytest.mark.parametrize("command", [["serve"], ["worker", "--broker", "redis://127.0.0.1:1/0"]])
def test_a_misspelt_setting_stops_start_up_naming_the_closest(command: list[str]) -> None:
    run = subprocess.run(
        [CUBEPROBE, *command],
        # the names are checked before the values: the bad port is never reached (and were
        # the check gone, start-up would stop on it at once, not serve until the timeout)
        env=_clean_env(CUBEPROBE_WORKRES="2", CUBEPROBE_MAX_SIZE="64", CUBEPROBE_PORT="eighty"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2
    lines = [line for line in run.stderr.splitlines() if "CUBEPROBE_" in line]
    want = "unknown setting CUBEPROBE_WORKRES (closest: CUBEPROBE_WORKERS)"
    assert len(lines) == 1 and lines[0].endswith(want), run.stderr  # MAX_SIZE is known, PORT unread
    assert "Traceback" not in run.stderr


def test_every_setting_and_directly_read_variable_is_known() -> None:
    from app.batches.settings import BatchSettings
    from app.setting_names import known_names, unknown_settings

    names = {*ServiceSettings.model_fields, *BatchSettings.model_fields}
    assert {f"CUBEPROBE_{n.upper()}" for n in names} <= known_names()
    # every CUBEPROBE_ variable the code reads with os.environ is listed
    read = set()
    for path in [*(ROOT / "app").rglob("*.py"), *(ROOT / "renderer").rglob("*.py")]:
        text = path.read_text()
        read |= set(re.findall(r"environ(?:\.get\(|\[)\"(CUBEPROBE_[A-Z0-9_]+)\"", text))
    assert read and read <= known_names()
    assert unknown_settings({"cubeprobe_max_size": "64", "OTHER_WORKRES": "1"}) == []


def test_settings_extend_the_render_limits(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CUBEPROBE_MAX_SIZE", "512")
    monkeypatch.setenv("CUBEPROBE_CORS_ORIGINS", "https://a.example, https://b.example/")
    settings = ServiceSettings()
    assert settings.max_size == 512
    assert settings.render_limits() == RenderLimits(max_size=512)
    assert settings.cors_origins == ["https://a.example", "https://b.example"]
    defaults = ServiceSettings.model_construct()
    assert defaults.host == "127.0.0.1" and defaults.port == 8000
    assert defaults.max_body_bytes == 32 << 20 and defaults.max_output_bytes == 512 << 20
    assert defaults.render_deadline_s == 60 and defaults.data_dir == Path("data")
    assert defaults.workers == len(os.sched_getaffinity(0))


def test_demo_request_command_matches_examples_file() -> None:
    out = subprocess.run(
        [CUBEPROBE, "demo-request"], capture_output=True, text=True, check=True, timeout=60
    ).stdout
    assert json.loads(out) == demo_request()
    assert json.loads((ROOT / "examples" / "demo.json").read_text()) == demo_request()


def test_render_subcommand_still_works(tmp_path: Path) -> None:
    out = tmp_path / "demo.png"
    subprocess.run(
        [CUBEPROBE, "render", "--demo", "--size", "16", "-o", str(out)], check=True, timeout=120
    )
    assert out.read_bytes().startswith(b"\x89PNG")


def test_render_via_server_matches_local(server: LiveServer, tmp_path: Path) -> None:
    req = tmp_path / "req.json"
    req.write_text(json.dumps(unique_request(size=24)))
    local, remote = tmp_path / "local.png", tmp_path / "remote.png"
    subprocess.run([CUBEPROBE, "render", str(req), "-o", str(local)], check=True, timeout=120)
    subprocess.run(
        [CUBEPROBE, "render", str(req), "-o", str(remote), "--server", server.url],
        check=True,
        timeout=120,
        env=_clean_env(),
    )
    assert remote.read_bytes() == local.read_bytes()


def test_client_retries_503_after_retry_after() -> None:
    calls: list[float] = []

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(time.monotonic())
        if len(calls) < 3:
            return httpx.Response(503, headers={"Retry-After": "0.2"}, json={"detail": "busy"})
        assert request.headers["authorization"] == "Bearer k-123456789"
        return httpx.Response(200, content=b"PNGDATA")

    client = CubeprobeClient(
        "http://test", api_key="k-123456789", transport=httpx.MockTransport(handler)
    )
    assert client.render({"size": 8}) == b"PNGDATA"
    assert len(calls) == 3
    assert calls[1] - calls[0] >= 0.19 and calls[2] - calls[1] >= 0.19


def test_client_raises_with_the_problem_detail() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        status = 503 if request.method == "GET" else 422
        return httpx.Response(status, json={"detail": "size: must be at most 2048"})

    client = CubeprobeClient(
        "http://test", retries=1, max_wait_s=0, transport=httpx.MockTransport(handler)
    )
    with pytest.raises(CubeprobeError, match="size: must be at most 2048") as info:
        client.render({"size": 99999})
    assert info.value.status == 422
    with pytest.raises(CubeprobeError) as info:
        client.fetch("0" * 64)
    assert info.value.status == 503  # retried, then given up


def test_retry_after_parsing() -> None:
    assert retry_after_seconds("3") == 3
    assert retry_after_seconds(None, default=1.5) == 1.5
    assert retry_after_seconds("Wed, 21 Oct 2015 07:28:00 GMT") == 0  # in the past
    assert retry_after_seconds("soon", default=2) == 2
