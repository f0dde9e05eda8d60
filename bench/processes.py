"""Processes the benchmarks start: a free loopback port, wait until ready, stop cleanly."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(url: str, timeout: float = 90.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if httpx.get(url, timeout=2).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    raise RuntimeError(f"{url} did not come up in {timeout} s")


@contextmanager
def process(
    cmd: list[str], env: dict[str, str], ready_url: str, log: Path, timeout: float = 90.0
) -> Iterator[None]:
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            cmd, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
        )
    try:
        wait_until(ready_url, timeout)
        yield
    finally:
        stop(proc)


def serve(data_dir: Path, **settings: str) -> tuple[subprocess.Popen[bytes], str]:
    """`cubeprobe serve` on a free port with none of the caller's CUBEPROBE_ variables, one
    worker and warnings only unless `settings` say otherwise, logging to data_dir/server.log;
    returns once /readyz answers."""
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    env.update(CUBEPROBE_WORKERS="1", CUBEPROBE_LOG_LEVEL="warning")
    env.update(settings, CUBEPROBE_PORT=str(port), CUBEPROBE_DATA_DIR=str(data_dir))
    with open(Path(data_dir) / "server.log", "ab") as out:
        proc = subprocess.Popen(
            [str(Path(sys.executable).parent / "cubeprobe"), "serve"],
            env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip
    url = f"http://127.0.0.1:{port}"
    wait_until(f"{url}/readyz")
    return proc, url


def stop(proc: subprocess.Popen[bytes]) -> None:
    """SIGTERM, then SIGKILL to its whole session if it has not exited within 30 s."""
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
